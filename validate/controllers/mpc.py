"""``mpc``: receding-horizon iLQR in the simulator, tracking the plan, TVLQR cost-to-go at the end.

TVLQR applies one linearisation along the plan for the whole run. Through contact that breaks as
soon as the simulated robot touches down at a different time than the plan (the linearisation
then describes the wrong contact mode). MPC re-linearises *along what the simulator will do from
the current state*: every ``replan`` steps (default 5 = 10 ms) it solves, from the measured state
x(t_k), a short optimal-control problem on the replay's own simulator variant (a private copy of
the environment),

    min Σ_{j=k}^{k+H−1} ½ (x_j − x̄_j)ᵀ Q_j (x_j − x̄_j) + ½ (u_j − ū_j)ᵀ R (u_j − ū_j)
        + ½ (x_{k+H} − x̄_{k+H})ᵀ P_{k+H} (x_{k+H} − x̄_{k+H})

over H = ``horizon`` / dt steps (default 0.3 s = 150 steps), with (x̄, ū) the plan at the
simulation steps (held at its last state after t_f), Q_j, R the tracking weights of
:mod:`.tracking` (CoM tracking, Bryson tolerances), and P the TVLQR Riccati cost-to-go along the
plan (:mod:`.lqr`) as the terminal cost (beyond t_f: Q_f). The problem is solved by
``iterations`` iLQR iterations (:func:`.ilqr_solver.solve`, line search on the true simulated
cost), warm-started from the previous solution shifted by ``replan`` steps (its tail from the
plan with the TVLQR gains); the first solve gets ``first_iterations``. Between re-plans the
controller applies the solution's locally optimal feedback law ``u_j = u*_j + G_j (x_j − x*_j)``.

Settings. Every constant is in one :class:`MPCSettings`; ``preset`` picks a named instance of
:data:`PRESETS` and the other options override its fields (unknown keys are tracking weights):

* ``default`` — the fast MPC. Its model is :class:`.dynamics.DirectDynamics`: rollouts straight
  on a private ``MjData`` (``mj_step``, or the external-force variants' own substeps with
  ``contact.apply`` — the same physics as ``env.step`` without the Gymnasium step, reward and
  recording); Jacobians kept per absolute step and re-linearised only where the nominal moved by
  more than ``relinearize_tol`` = 0.1 tracking tolerances since they were taken (after a shift:
  the new tail and the steps the last line search changed); the warm start is the previous
  solution's own prediction when the measured state is within ``prediction_tol`` = 1e-3
  tolerances of it (it is the same simulator), so only the new tail is simulated; the solver
  constants :data:`.ilqr_solver.MPC_SETTINGS` (α ∈ {1, ½, ¼}, one μ increase per iteration, then
  the warm start is kept — the next re-plan is 10 ms away); Jacobians by forward differences
  (``fd_centred=False``: nx + nu + 1 steps instead of 2 (nx + nu); with the CoM tolerance of
  5 cm, over the 18 replays from five starts each, 13.0 successes of 18 against 13.2 with
  centred ones, a difference within the replays' chance; docs/results ``mpc_quality``). Its
  backward pass, its rollout loop and (on the external-force variants) its linearisations
  run in C (:mod:`.native`). Its CoM is tracked within 2 cm (:data:`MPC_WEIGHTS`), and its
  horizon is the task's (``Task.mpc_horizon``, ``task_horizon=True``): 0.6 s for the planar
  hopper's ``hop_forward``, 0.5 s for the biped's ``step_forward``, 0.3 s for the other tasks
  (the 3D hopper's among them; notes at :data:`MPC_WEIGHTS`). Speeds: docs/results
  ``mpc_speed``.
* ``short`` — ``default`` with the shared 5-cm CoM tolerance and a 0.3-s horizon for every
  task (the default until 2026-12-18): faster for the planar hopper and the biped, but
  13.0 successes of 18 over five starts against ``default``'s (docs/results ``mpc_quality``),
  and a planar hopper that stands at the end in 3.8 of 6 variants.
* ``legacy`` — the original algorithm, kept to time the new one against it in one run
  (``benchmarks.bench_replay --mpc-presets legacy,default``): rollouts as env steps through
  :func:`validate.rollout.simulate`, every step re-linearised every iteration by centred
  differences, the NumPy backward pass, the solver constants of
  :data:`.ilqr_solver.MPC_LEGACY_SETTINGS` (α down to 1/64, μ ≤ 1e8, plain decrease).
* ``fast`` — ``short`` on a coarser model: on the MuJoCo-contact variants one model step is
  ``model_steps`` = 5 simulation steps (10 ms; the 0.3-s horizon is 30 steps, re-planned every
  model step). Measured on the task-default plans: 2.9–5.6× real time under ``mujoco`` but
  8.8 successes of 18 over five starts against ``default``'s 13.0 (the 3D hopper at rest in
  2.2 of 6 against 4.2), and a biped that falls under ``mujoco_stiff``, whose 5-ms contact
  time constant the 10-ms model cannot represent. Not the default for that reason. A 4-ms
  model (``model_steps=2``, ``replan=4``) was measured too: 9 of 18 against 11 on the same
  (50-node 3D) plans, the biped falling under ``mujoco_stiff`` again.

Tried and left off by default (single runs on the planar hopper during development, on a
loaded machine; not in docs/results): re-planning every 10 steps (half the solves; ``mujoco_elliptic`` then falls), a looser
``relinearize_tol`` of 0.5 (a third of the solves found no decrease), a "rest" phase that
tightened the velocity (and position) tolerances over the plan's last seconds (the options
were removed since; a velocity scale of 0.2 lowered the final base speed but the hopper kept hopping in place;
with positions too it hopped higher).

Tried on the planar hopper with the 2-cm CoM tolerance and left off (six variants from five
starts each, 2026-12-18; successes of 6 on average, against 4.4 at 0.5 s and 5.0 at 0.6 s):
at 0.5 s, a rest phase that tightened the velocity tolerances once the plan's base had
stopped (× 0.5: 3.8; × 0.25: 3.0) or replaced the plan's last small hops by its final
equilibrium (3.2); a base-velocity tolerance of 0.25 m/s throughout (1.8); plans of 50, 56
and 80 nodes, which reach rest sooner but track worse in MuJoCo (1.0-3.0 of 6 with either
CoM tolerance); at 0.6 s, no second backward pass per re-plan (``retries=0``: 4.2) and
α ∈ {1, ½} (4.0). The spread of those last two, small changes of the solver, is the size of
the chance in such counts: the 0.6-s horizon was chosen among these settings, so read its
5.0 with that margin.

Real time. ``budget_s`` gives every re-plan after the first a wall-clock budget (anytime iLQR:
no new iteration or line-search candidate after it); ``realtime=True`` (``validate replay
--realtime``) sets it to the re-plan period (``replan`` × dt = 10 ms) and applies a solve that
overran it late, from the step at which it would have finished in real time (the previous
solution goes on meanwhile) — its effect on the replay is then measured, not assumed.
``describe()`` reports solves, per-solve wall-clock percentiles (p50, p90, max), deadline misses,
the largest lateness in steps, and for ``direct`` the time in rollouts, derivatives and the rest
(backward pass and bookkeeping: Python), with the counts of linearised and reused steps and of
line-search rollouts abandoned early (:meth:`.dynamics.DirectDynamics.rollout` ``stop_above``:
a candidate whose stage cost already exceeds the nominal's cannot be accepted; the C loops
stop it there, the line search's decisions unchanged).

Stop rule: MPC re-plans from the measured state toward the plan's end, so it may leave the
plan's path on its way; :attr:`MPC.follows_plan` is False and a replay stops it only for a fall
(or NaN, MuJoCo warnings), not for the ``base_error`` rule of the path followers.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from validate.controllers.base import Controller
from validate.controllers.dynamics import DirectDynamics, EnvDynamics
from validate.controllers.gain_cache import GAINS, plan_fingerprint
from validate.controllers.ilqr_solver import MPC_LEGACY_SETTINGS, MPC_SETTINGS, ILQRProblem, ILQRSettings, solve
from validate.controllers.tracking import weight_matrices
from validate.controllers.tvlqr import check_lqr_options, tvlqr_gains
from validate.sim import FD_EPS


DYNAMICS = ("env", "direct")


@dataclass(frozen=True)
class MPCSettings:
    """Every setting of the MPC (see the module docstring)."""

    #: receding horizon, s
    horizon: float = 0.3
    #: use the task's own horizon (``assets.tasks.Task.mpc_horizon``) where it sets one, in
    #: place of ``horizon`` (an explicit ``horizon`` option turns this off)
    task_horizon: bool = False
    #: simulation steps between re-plans
    replan: int = 5
    #: simulation steps per MPC model step on the MuJoCo-contact variants: the MPC's private
    #: model runs at ``model_steps`` × the MJCF timestep, so a horizon has ``model_steps`` ×
    #: fewer steps to roll out, linearise and pass backward; ``replan`` must be a multiple of
    #: it. Between the model's nodes the feedback compares the measured state with the
    #: prediction interpolated linearly in time. MuJoCo's contact is implicit and stays stable
    #: at 10 ms (its solref time constant is clamped to ≥ 2 timesteps: a softer model contact);
    #: the external-force variants' explicit laws are not (they fell at 4 and 10 ms on the
    #: planar hopper), so they always use 1.
    model_steps: int = 1
    #: iLQR iterations per re-plan, and of the first solve
    iterations: int = 1
    first_iterations: int = 5
    #: linearise every ``every``-th step (hold in between); FD step
    every: int = 1
    eps: float = FD_EPS
    #: ``direct``: centred finite differences (2 (nx + nu) steps per linearisation) or forward
    #: ones (nx + nu + 1: half the cost; the Jacobians differ by O(eps))
    fd_centred: bool = True
    #: tracking cost: CoM or base, Bryson tolerances (validate.controllers.tracking)
    track: str = "com"
    weights: dict = field(default_factory=dict)
    #: the iLQR solver's constants
    solver: ILQRSettings = MPC_LEGACY_SETTINGS
    #: the MPC's model: ``env`` (env steps through validate.rollout.simulate, every step
    #: re-linearised) or ``direct`` (validate.controllers.dynamics.DirectDynamics)
    dynamics: str = "env"
    #: ``direct``: re-linearise a step only when its nominal moved by more than this many
    #: tracking tolerances since its Jacobians were taken (None: every step, every iteration)
    relinearize_tol: float | None = None
    #: wall-clock budget per re-plan, s (anytime iLQR: no new iteration or line-search
    #: candidate after it); None: no budget
    budget_s: float | None = None
    #: real-time mode: the budget is the re-plan period (``replan`` × dt) unless ``budget_s`` is
    #: set, and a solve that overruns it is applied late, from the step at which it would have
    #: finished in real time (the previous solution goes on meanwhile)
    realtime: bool = False
    #: ``direct``: when the measured state is within ``prediction_tol`` tracking tolerances of
    #: the previous solution's prediction (same simulator: it is, up to the contact solver's
    #: warm start), that prediction is the new nominal and only the new tail is simulated
    #: (None: always roll the shifted solution out again)
    prediction_tol: float | None = None

    def horizon_for(self, task) -> float:
        """The receding horizon for ``task`` (an ``assets.tasks.Task``), s."""
        own = getattr(task, "mpc_horizon", None) if self.task_horizon else None
        return float(self.horizon if own is None else own)

    def __post_init__(self):
        if not (isinstance(self.horizon, (int, float)) and self.horizon > 0):
            raise ValueError(f"mpc horizon must be a positive number of seconds, got {self.horizon!r}")
        for name in ("replan", "iterations", "first_iterations", "model_steps"):
            val = getattr(self, name)
            if int(val) != val or val < 1:
                raise ValueError(f"mpc {name} must be a positive integer, got {val!r}")
        if self.replan % self.model_steps:
            raise ValueError(f"mpc replan ({self.replan}) must be a multiple of model_steps ({self.model_steps})")
        if self.model_steps > 1 and self.dynamics != "direct":
            raise ValueError("mpc model_steps > 1 needs dynamics='direct'")
        if self.dynamics not in DYNAMICS:
            raise ValueError(f"mpc dynamics must be one of {', '.join(DYNAMICS)}, got {self.dynamics!r}")
        if self.relinearize_tol is not None and not (self.relinearize_tol >= 0):
            raise ValueError(f"mpc relinearize_tol must be non-negative or None, got {self.relinearize_tol!r}")
        if self.budget_s is not None and not (self.budget_s > 0):
            raise ValueError(f"mpc budget_s must be a positive number of seconds or None, got {self.budget_s!r}")


#: the tracking tolerances of the ``default`` preset that differ from the controllers' shared
#: ones (tracking.DEFAULT_WEIGHTS): the CoM position within 2 cm instead of 5. With 5 cm the MPC
#: settles 1-3 cm from the goal, a steady compromise with the other states' tolerances (16 mm
#: planar, 33 mm 3D hopper under ``spring_damper``, identical from every start). Measured over
#: the 18 replays from five starts each (benchmarks.mpc_quality, 2026-12-18, 0.3-s horizon):
#: median final error over all starts 8.0 / 6.1 / 4.0 mm with 5 / 3 / 2 cm; successes 13.0 /
#: 9.2 / 13.2 of 18 (the counts swing with the setting by more than their chance, ±0.6). At
#: 0.3 s and 2 cm the planar hopper under ``mujoco_soft`` fell at 0.66 s, before open loop
#: (0.82 s); the planar hopper's longer horizon (below) holds it to 0.90 s.
#:
#: The tasks' horizons (``Task.mpc_horizon``, used by ``default``; other tasks 0.3 s).
#: Measured with the 2-cm CoM tolerance on the task-default plans, six variants from five starts
#: each (benchmarks.mpc_quality, 2026-12-18): the planar hopper succeeded (within 5 cm,
#: standing) in 3.2 / 4.4 / 5.0 of 6 variants at 0.3 / 0.5 / 0.6 s (at 0.6 s in all 25 replays
#: outside ``mujoco_soft``, which still falls at 0.79-1.44 s), the biped in 5.0 / 5.8 at 0.3 /
#: 0.5 s. At 0.3 s the small hops the planar plan makes on its way to rest leave the simulated
#: hopper bouncing on its leg spring at t_f (base speed above the 0.25-m/s standing bar); a
#: horizon that spans a flight and the landing after it (the planar plan's first flight lasts
#: 0.34 s) lets the MPC see the landing it sets up. The 3D hopper keeps 0.3 s (5.0 of 6
#: there): its real-time factors (0.61x under ``mujoco``, 0.41x under ``smooth`` in the
#: landing run; 0.29x in a slower run) have no room for a longer one. Per task, not per robot:
#: on the planar hopper's ``step_up`` the 0.6-s horizon falls from every start, 0.3 s lands
#: (assets/tasks.py)
MPC_WEIGHTS = {"base_pos": 0.02}

_DIRECT = dict(dynamics="direct", relinearize_tol=0.1, prediction_tol=1e-3, solver=MPC_SETTINGS, fd_centred=False)

#: named settings: ``legacy`` the original MPC, ``default`` the fast one (module docstring)
PRESETS: dict[str, MPCSettings] = {
    "legacy": MPCSettings(),
    "default": MPCSettings(**_DIRECT, weights=dict(MPC_WEIGHTS), task_horizon=True),
    "short": MPCSettings(**_DIRECT),
    "fast": MPCSettings(**_DIRECT, model_steps=5),
}
DEFAULT_PRESET = "default"


def mpc_settings(preset: str = DEFAULT_PRESET, **options) -> MPCSettings:
    """The settings of ``preset`` with ``options`` replacing fields (unknown keys are tracking
    weights)."""
    if preset not in PRESETS:
        raise ValueError(f"unknown mpc preset {preset!r}; allowed: {', '.join(PRESETS)}")
    base = PRESETS[preset]
    names = {f.name for f in dataclasses.fields(MPCSettings)} - {"weights"}
    fields_ = {k: v for k, v in options.items() if k in names}
    if "horizon" in fields_ and "task_horizon" not in fields_:
        fields_["task_horizon"] = False  # an explicit horizon holds for every task
    weights = {**base.weights, **{k: v for k, v in options.items() if k not in names}}
    return dataclasses.replace(base, weights=weights, **fields_)


class MPC(Controller):
    name = "mpc"
    #: MPC re-plans from the measured state toward the plan's end and goal: leaving the plan's
    #: path on the way is not a failure, so a replay stops it only for falling (or NaN, warnings)
    follows_plan = False

    def __init__(self, preset: str = DEFAULT_PRESET, **options):
        self.settings = s = mpc_settings(preset, **options)
        self.preset = preset
        self.cost = check_lqr_options(self.name, s.every, s.eps, s.track, s.weights)
        self.solves, self.solve_time_s, self.mu = 0, 0.0, s.solver.mu_init
        self.linearization_time_s, self.cached = 0.0, False
        self.solve_times: list[float] = []

    # ------------------------------------------------------------------ offline part
    def prepare(self, plan, env, t, X_ref, U_ref):
        from validate.sim import make_env

        s = self.settings
        t0 = time.perf_counter()
        self.X_ref, self.U_ref = X_ref, U_ref
        self.sim = make_env(env.robot, env.sim_contact, goal=env.goal, task=env.task.name)  # private simulator copy
        self.lo, self.hi = env.model.actuator_ctrlrange.T.copy()
        T, dt = len(t), env.dt
        self.dt = dt
        self.ms = ms = 1 if env.contact.external else s.model_steps
        self.horizon = s.horizon_for(env.task)
        self.H = H = max(1, int(round(self.horizon / (dt * ms))))  # model steps
        Hf = H * ms  # simulation steps
        xT = np.concatenate(plan.sample(t[-1] + dt)[:2], axis=1)[0]
        # the reference padded by Hf steps at the plan's final state (and its last control)
        Xp = np.vstack((X_ref, np.repeat(xT[None], Hf + 1, axis=0)))
        Up = np.vstack((U_ref, np.repeat(U_ref[-1:], Hf, axis=0)))
        Qk, self.R, Qf = self.cost.matrices(env.model, Xp, dt)
        # TVLQR along the plan: gains for warm-start tails, cost-to-go P for the terminal cost
        # (cached before the padding below, so the horizon is not part of the key)
        key = ("mpc-tvlqr", plan_fingerprint(plan), env.robot, env.sim_contact, float(dt), T, float(t[0]),
               s.every, s.eps) + self.cost.key()
        hit = GAINS.get(key)
        if hit is not None:
            K, P = hit["K"], hit["P"]
            self.cached = True
        else:
            K, P = tvlqr_gains(env, X_ref, U_ref, self.cost, s.every, s.eps, Qk=Qk[:T], Qf=Qf)
            GAINS.put(key, {"K": K, "P": P})
            self.cached = False
        K = np.concatenate((K, np.repeat(K[-1:], Hf, axis=0)))
        P = np.concatenate((P, np.repeat(Qf[None], Hf, axis=0)))
        # the MPC's grid: every ms-th simulation step. The weights are per step (Bryson: dt /
        # tolerance², tracking.weight_matrices), so a model step of ms × dt weighs ms times
        # one simulation step; the cost-to-go P is per state, the same on either grid.
        self.Xp, self.Up, self.K, self.P = Xp[::ms], Up[::ms], K[::ms], P[::ms]
        self.Qk = Qk[::ms] * ms if ms > 1 else Qk
        self.Rm = self.R * ms
        if ms > 1:  # the private model takes ms simulation steps' time per step (same substeps)
            self.sim.model.opt.timestep *= ms
        if s.dynamics == "env":
            self.dynamics = EnvDynamics(self.sim, eps=s.eps, every=s.every)
        else:
            Q, R, _ = weight_matrices(env.model, self.cost.weights, dt)
            self.dynamics = DirectDynamics(self.sim, len(self.Xp), np.sqrt(dt / np.diag(Q)), np.sqrt(dt / np.diag(R)),
                                           eps=s.eps, relinearize_tol=s.relinearize_tol, centred=s.fd_centred)
        self.k0, self.Xs, self.Us, self.Gs = None, None, None, None
        self.last_solve_k, self.pending = None, None
        self.solves, self.solve_time_s, self.mu = 0, 0.0, s.solver.mu_init
        self.solve_times, self.iterations_done, self.stops = [], [], {}
        self.deadline_misses, self.late_steps = 0, []
        self.backward_passes = self.candidates = self.predicted = 0
        self.budget = s.budget_s if s.budget_s is not None else (s.replan * dt if s.realtime else None)
        self.linearization_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ online part
    def _warm_start(self, k):
        """Nominal controls and gains for the window of model steps [k, k+H) (simulation step
        k × ms): the last solution shifted, its tail the plan with the TVLQR gains."""
        H = self.H
        Xr, Ur = self.Xp[k:k + H + 1], self.Up[k:k + H]
        Xn, Un, G = Xr.copy(), Ur.copy(), -self.K[k:k + H].copy()
        if self.Us is not None:
            j = k - self.k0 // self.ms
            n = H - j
            if n > 0:
                Xn[:n + 1], Un[:n], G[:n] = self.Xs[j:], self.Us[j:], self.Gs[j:]
        return Xn, Un, G

    def _solve(self, k, x):
        """A solution (k, X, U, G) from state x at step k, its wall-clock time; None when no
        rollout could be simulated (then the fallback (k, Xn, Un, G) is returned as well)."""
        t0 = time.perf_counter()
        s, H, dyn = self.settings, self.H, self.dynamics
        deadline = None if self.budget is None or self.Us is None else t0 + self.budget
        k_sim, k = k, k // self.ms  # simulation step, model step (replan is a multiple of ms)
        Xr, Ur = self.Xp[k:k + H + 1], self.Up[k:k + H]
        problem = ILQRProblem(Xr, Ur, self.Qk[k:k + H], self.Rm, self.P[k + H], Xr[H], self.lo, self.hi)
        dyn.offset = k
        Xn, Un, G = self._warm_start(k)
        X = None
        if s.prediction_tol is not None and self.Us is not None and s.dynamics == "direct":
            j = k - self.k0 // self.ms
            n = H - j
            if 0 < n and np.max(np.abs(x - self.Xs[j]) * dyn.inv_x) <= s.prediction_tol:
                Xt, Ut = dyn.rollout(Xn[n], Xn[n:], Un[n:], np.zeros_like(Un[n:]), G[n:], 0.0)
                if Xt is not None:
                    X, U = Xn.copy(), Un.copy()
                    X[0] = x
                    X[n:], U[n:] = Xt, Ut
                    self.predicted += 1
        if X is None:
            X, U = dyn.rollout(x, Xn, Un, np.zeros_like(Un), G, 0.0)
        if X is None:  # the warm start broke the simulation: plan + TVLQR from here
            Xn, Un, G = Xr.copy(), Ur.copy(), -self.K[k:k + H]
            X, U = dyn.rollout(x, Xn, Un, np.zeros_like(Un), G, 0.0)
        if X is None:
            return (k_sim, Xn, Un, G), None
        J = problem.cost(X, U)
        iterations = s.first_iterations if self.Us is None else s.iterations
        res = solve(dyn, problem, x, X, U, J, G, iterations, s.solver, mu=self.mu, deadline=deadline)
        self.mu = res.mu
        elapsed = time.perf_counter() - t0
        self.solves += 1
        self.solve_time_s += elapsed
        self.solve_times.append(elapsed)
        self.iterations_done.append(res.iterations)
        self.backward_passes += res.backward_passes
        self.candidates += res.rollouts
        self.stops[res.reason] = self.stops.get(res.reason, 0) + 1
        return (k_sim, res.X, res.U, res.G), elapsed

    def _adopt(self, sol):
        self.k0, self.Xs, self.Us, self.Gs = sol

    def control(self, k, x):
        s = self.settings
        if self.pending is not None and k >= self.pending[0]:
            self._adopt(self.pending[1])
            self.pending = None
        if self.pending is None and (self.last_solve_k is None or k - self.last_solve_k >= s.replan):
            first = self.Us is None
            sol, elapsed = self._solve(k, np.asarray(x, dtype=float))
            self.last_solve_k = k
            if elapsed is None or first or self.budget is None or elapsed <= self.budget:
                self._adopt(sol)
            else:
                self.deadline_misses += 1
                late = int(np.ceil(elapsed / self.dt))  # steps the real-time solve would have taken
                if s.realtime:
                    self.late_steps.append(late)
                    self.pending = (k + late, sol)
                else:
                    self._adopt(sol)
        j, r = divmod(k - self.k0, self.ms)
        if j >= len(self.Us):
            j, r = len(self.Us) - 1, 0
        xs = self.Xs[j] if r == 0 else self.Xs[j] + (r / self.ms) * (self.Xs[j + 1] - self.Xs[j])
        return self.Us[j] + self.Gs[j] @ (x - xs)

    def timing(self) -> dict:
        """Per-solve wall-clock percentiles (ms), deadline misses, and where the time went."""
        st = np.array(self.solve_times) * 1e3
        out = {"solves": self.solves, "solve_time_s": self.solve_time_s,
               "solve_time_p50_ms": float(np.percentile(st, 50)) if st.size else None,
               "solve_time_p90_ms": float(np.percentile(st, 90)) if st.size else None,
               "solve_time_max_ms": float(st.max()) if st.size else None,
               "budget_ms": None if self.budget is None else 1e3 * self.budget,
               "deadline_misses": self.deadline_misses if self.budget is not None else None,
               "late_steps_max": max(self.late_steps) if self.late_steps else 0,
               "iterations_mean": float(np.mean(self.iterations_done)) if self.iterations_done else None,
               "solver_stops": dict(self.stops), "backward_passes": self.backward_passes,
               "line_search_rollouts": self.candidates, "warm_starts_from_prediction": self.predicted}
        dyn = getattr(self, "dynamics", None)
        if isinstance(dyn, DirectDynamics):
            out.update(rollout_s=dyn.rollout_s, linearize_s=dyn.linearize_s,
                       other_s=self.solve_time_s - dyn.rollout_s - dyn.linearize_s,
                       rollouts=dyn.rollouts, rollout_steps=dyn.steps, linearized_steps=dyn.linearized,
                       reused_linearizations=dyn.reused, abandoned_rollouts=dyn.abandoned)
        return out

    def describe(self):
        s = self.settings
        out = {"preset": self.preset, "every": s.every, "eps": s.eps, "track": s.track, "weights": self.cost.weights,
               "linearization_time_s": self.linearization_time_s, "cached": self.cached,
               "horizon_s": getattr(self, "horizon", s.horizon), "replan_steps": s.replan, "model_steps": s.model_steps, "iterations": s.iterations,
               "first_iterations": s.first_iterations, "dynamics": s.dynamics,
               "relinearize_tol": s.relinearize_tol, "realtime": s.realtime}
        out.update(self.timing())
        return out
