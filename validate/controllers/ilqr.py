"""``ilqr``: refine the plan *in the simulator* (iterative LQR), then track the refined run with TVLQR.

Why. A plan is dynamically consistent with the planner's contact model, not with the
simulator's: the report's soft ground is an undamped spring that returns the landing energy,
its mechanical stop is an under-damped bumper, MuJoCo's contact and joint limit are critically
damped soft constraints. TVLQR about such a reference fights a trajectory the simulator cannot
follow (measured on the planar hopper: 0.2–0.9 m final goal error under ``mujoco``). Here the
reference itself is projected onto the simulator's dynamics first.

Refinement (offline, in :meth:`ILQR.prepare`). Minimise, over the controls of the replay's own
simulator variant (or of ``refine_contact``), from the plan's initial state, the tracking cost of
:mod:`.tracking` against the plan sampled at the simulation steps (CoM tracking, Bryson
tolerances) — i.e. *the simulator trajectory nearest the plan*, ending where the plan ends (Q_f
with ``terminal_scale`` 100: 5 mm / 5 cm·s⁻¹ at the end). Solver: :func:`.ilqr_solver.solve` with
:data:`.ilqr_solver.REFINE_SETTINGS` (μ ≤ 1e10, Armijo 1e-4 on the predicted decrease, tol
``tol``) on :class:`.dynamics.EnvDynamics` (rollouts through :func:`validate.rollout.simulate`,
``mjd_transitionFD`` on the MuJoCo variants). The first nominal is the TVLQR closed-loop run along
the plan. Stops after ``iterations`` or when the relative decrease is below ``tol``.

Tracking. The refined run (x*, u*) is the reference of a :class:`.tvlqr.TVLQR` (same weights as
``tvlqr``, its own ``terminal_scale``), so the replay applies ``u_k = u*_k − K_k (x_k − x*_k)``. In
the variant it was refined in, the replay reproduces the refined run (to MuJoCo's warm-start
round-off); in another variant (``refine_contact`` ≠ the replay's) it is a tracking problem
across a contact-model mismatch.

Horizon continuation. The TVLQR run falls (planar hopper, default plan: at 0.68 s); an iLQR on
the whole 2 s from there linearises a robot lying on the ground, and where it ends up depends on
round-off: a relative change of 1e-12 in the plan's controls, 0.1–1 % in the FD step, or the
~1e-14 per-step difference of MuJoCo 4.1.0's contact stepping against 4.0.1's each sent it to a
refined run that itself falls (cost 4500–7400 instead of 154; 8 of 9 such runs). So the horizon
grows in stages of ``stage`` seconds (default 0.25 s): stage s refines the first T_s steps (at
most ``stage_iterations`` iterations, default 5) with the TVLQR Riccati cost-to-go P_{T_s} of the
refinement weights along the plan as terminal cost (as :mod:`.mpc` does), from the previous
stage's solution continued by the TVLQR run along the plan; the last stage is the problem above
(``iterations``, Q_f). ``stage=0`` is the single-stage iLQR.

``describe()`` reports the refinement: iterations, cost before/after, the change it made to
the plan (``refine_du_rms``: RMS of u* − ū per actuator, in control units; ``refine_dbase_max_m``:
max base deviation of x* from the plan), time, and the reason it stopped.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from validate.controllers.base import Controller
from validate.controllers.dynamics import EnvDynamics
from validate.controllers.gain_cache import GAINS
from validate.controllers.ilqr_solver import REFINE_SETTINGS, ILQRProblem, solve
from validate.controllers.lqr import riccati
from validate.controllers.tracking import DEFAULT_WEIGHTS
from validate.controllers.tvlqr import TVLQR, tvlqr_gains
from validate.sim import FD_EPS

REFINE_TERMINAL_SCALE = 100.0
#: horizon continuation: seconds of the plan added per stage, iterations of each stage but the last
STAGE_S = 0.25
STAGE_ITERATIONS = 5


class ILQR(Controller):
    name = "ilqr"

    def __init__(self, iterations: int = 30, tol: float = 1e-4, refine_contact: str | None = None,
                 refine_terminal_scale: float = REFINE_TERMINAL_SCALE, every: int = 1, eps: float = FD_EPS,
                 track: str = "com", stage: float = STAGE_S, stage_iterations: int = STAGE_ITERATIONS,
                 verbose: bool = False, **weights):
        self.tracker = TVLQR(every=every, eps=eps, track=track, **weights)
        if int(stage_iterations) != stage_iterations or stage_iterations < 0:
            raise ValueError(f"ilqr stage_iterations must be a non-negative integer, got {stage_iterations!r}")
        if not (stage >= 0):
            raise ValueError(f"ilqr stage must be a non-negative number of seconds, got {stage!r}")
        self.stage, self.stage_iterations = float(stage), int(stage_iterations)
        if int(iterations) != iterations or iterations < 0:
            raise ValueError(f"ilqr iterations must be a non-negative integer, got {iterations!r}")
        if not (tol > 0):
            raise ValueError(f"ilqr tol must be positive, got {tol!r}")
        if not (refine_terminal_scale > 0):
            raise ValueError(f"ilqr refine_terminal_scale must be positive, got {refine_terminal_scale!r}")
        if refine_contact is not None:
            import envs

            if refine_contact not in envs.SIM_CONTACTS:
                raise ValueError(f"unknown refine_contact {refine_contact!r}; allowed: {', '.join(envs.SIM_CONTACTS)}")
        self.iterations, self.tol = int(iterations), float(tol)
        self.settings = dataclasses.replace(REFINE_SETTINGS, tol=self.tol)
        self.refine_contact = refine_contact
        self.refine_terminal_scale = float(refine_terminal_scale)
        self.verbose = bool(verbose)
        self.refine: dict = {}
        self.linearization_time_s, self.cached = 0.0, False

    @property
    def X_ref(self):
        return self.tracker.X_ref

    @property
    def U_ref(self):
        return self.tracker.U_ref

    @property
    def K(self):
        return self.tracker.K

    # ------------------------------------------------------------------ the refinement
    def refine_plan(self, plan, env, t, X_ref, U_ref):
        """(x* (T+1, nx), u* (T, nu), info): the iLQR refinement of the module docstring."""
        t0 = time.perf_counter()
        renv = env
        if self.refine_contact is not None and self.refine_contact != env.sim_contact:
            from validate.sim import make_env

            renv = make_env(env.robot, self.refine_contact, goal=env.goal, task=env.task.name)
        lo, hi = renv.model.actuator_ctrlrange.T.copy()
        T = U_ref.shape[0]
        xT = np.concatenate(plan.sample(t[-1] + env.dt)[:2], axis=1)[0]
        cost = self.tracker.cost.with_terminal_scale(self.refine_terminal_scale)
        Qk, R, Qf = cost.matrices(renv.model, np.vstack((X_ref, xT)), renv.dt)
        problem = ILQRProblem(X_ref, U_ref, Qk[:T], R, Qf, xT, lo, hi)
        dyn = EnvDynamics(renv, eps=self.tracker.eps, every=self.tracker.every)
        # first nominal: TVLQR (tracking weights) closed loop along the plan
        K0 = tvlqr_gains(renv, X_ref, U_ref, self.tracker.cost, self.tracker.every, self.tracker.eps)[0]
        zeros = np.zeros_like(U_ref)
        X, U = dyn.rollout(X_ref[0], X_ref, U_ref, zeros, -K0, 0.0)
        if X is None:  # TVLQR itself stopped the simulation: start from the open-loop run
            X, U = dyn.rollout(X_ref[0], X_ref, U_ref, zeros, np.zeros_like(K0), 0.0)
        if X is None:
            raise RuntimeError("ilqr: neither the TVLQR nor the open-loop run of the plan could be simulated")
        J0 = problem.cost(X, U)
        G0 = -K0
        log = (lambda msg: print(msg, flush=True)) if self.verbose else None
        X, U, J, its, reason, history, stages = self._staged(dyn, problem, X, U, J0, G0, T, log)
        if renv is not env:
            renv.close()
        from validate.metrics import kinematics

        base = kinematics(env.robot).base_dofs
        info = {"iterations": its, "stop": reason, "cost_initial": J0, "cost_final": J, "stages": stages,
                "refine_contact": renv.sim_contact if renv is not env else env.sim_contact,
                "refine_du_rms": np.sqrt(np.mean((U - U_ref) ** 2, axis=0)).tolist(),
                "refine_dbase_max_m": float(np.max(np.linalg.norm(X[:T, base] - X_ref[:, base], axis=1))),
                "refine_time_s": time.perf_counter() - t0, "cost_history": history}
        return X, U, info

    def _staged(self, dyn, problem: ILQRProblem, X, U, J0: float, G0, T: int, log):
        """Horizon continuation (module docstring): stage s refines the first T_s steps for at most
        ``stage_iterations`` iterations, with the Riccati cost-to-go P_{T_s} of the refinement
        weights along the plan as terminal cost at the plan's state, from the previous stage's
        solution continued by the TVLQR run along the plan; the last stage is the whole problem
        (``iterations``, Q_f). ``stage = 0``: one stage. Returns (X, U, J, iterations, stop
        reason, cost history, per-stage summary)."""
        Xr, Ur = problem.Xr, problem.Ur
        step = int(round(self.stage / dyn.env.dt)) if self.stage > 0 else T
        horizons = [*range(step, T, step), T] if 0 < step < T else [T]
        P = None
        if len(horizons) > 1:
            A0, B0 = dyn.linearize(Xr[:T], Ur)
            _, P = riccati(A0, B0, problem.Qk, problem.R, problem.Qf)
        Xs, Us, Gs, done = X, U, G0, 0
        its, reason, history, stages, J = 0, "iterations", [J0], [], J0
        for Th in horizons:
            last = Th == T
            Xn = np.vstack((Xs[:done], Xr[done:Th + 1]))
            Un = np.vstack((Us[:done], Ur[done:Th]))
            Gn = np.concatenate((Gs[:done], G0[done:Th]))
            if done:  # the previous solution's feedback law, then TVLQR along the plan
                Xn, Un = dyn.rollout(Xr[0], Xn, Un, np.zeros_like(Un), Gn, 0.0)
                if Xn is None:
                    break
            sub = problem if last else ILQRProblem(Xr[:Th + 1], Ur[:Th], problem.Qk[:Th], problem.R, P[Th], Xr[Th],
                                                   problem.lo, problem.hi)
            Jn = sub.cost(Xn, Un)
            res = solve(dyn, sub, Xr[0], Xn, Un, Jn, Gn, self.iterations if last else self.stage_iterations,
                        self.settings, log=log)
            Xs, Us, Gs, done = res.X, res.U, res.G, Th
            its, reason, J = its + res.iterations, res.reason, res.J
            history += res.history[1:]
            stages.append({"horizon_steps": Th, "iterations": res.iterations, "cost": res.J, "stop": res.reason})
        if done < T:  # a stage's start could not be simulated: the single-stage result instead
            res = solve(dyn, problem, Xr[0], X, U, J0, G0, self.iterations, self.settings, log=log)
            return res.X, res.U, res.J, its + res.iterations, res.reason, history + res.history[1:], stages
        return Xs, Us, J, its, reason, history, stages

    # ------------------------------------------------------------------ Controller API
    def prepare(self, plan, env, t, X_ref, U_ref):
        tr = self.tracker
        key = ("ilqr",) + tr.cache_key(plan, env, t) + (self.iterations, self.tol, self.refine_contact,
                                                         self.refine_terminal_scale, self.stage, self.stage_iterations)
        hit = GAINS.get(key)
        if hit is not None:
            tr.track_reference(hit["X"], hit["U"], hit["K"])
            self.refine, self.linearization_time_s, self.cached = hit["refine"], hit["time"], True
            return
        t0 = time.perf_counter()
        X, U, self.refine = self.refine_plan(plan, env, t, X_ref, U_ref)
        K = tvlqr_gains(env, X[:-1], U, tr.cost, tr.every, tr.eps)[0]
        tr.track_reference(X[:-1], U, K)
        self.linearization_time_s = time.perf_counter() - t0
        self.cached = False
        GAINS.put(key, {"X": tr.X_ref, "U": tr.U_ref, "K": K, "refine": self.refine,
                        "time": self.linearization_time_s})

    def control(self, k, x):
        return self.tracker.control(k, x)

    def describe(self):
        out = self.tracker.describe()
        out.update(linearization_time_s=self.linearization_time_s, cached=self.cached,
                   iterations=self.iterations, tol=self.tol, refine_terminal_scale=self.refine_terminal_scale,
                   stage=self.stage, stage_iterations=self.stage_iterations,
                   refine={k: v for k, v in self.refine.items() if k != "cost_history"})
        return out


__all__ = ["ILQR", "DEFAULT_WEIGHTS"]
