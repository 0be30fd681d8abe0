"""The simulator as the iLQR solver sees it (:mod:`validate.controllers.ilqr_solver`): closed-loop
rollouts of a feedback policy and linearisation along a nominal run.

:class:`EnvDynamics` runs every candidate through :func:`validate.rollout.simulate` on a
Gymnasium env of :mod:`envs` (``env.reset(seed=0)``, ``env.set_state``, env steps; falls are not a
stop, the cost judges the run) and linearises every ``every``-th step with
:class:`validate.sim.Linearizer`. It is the ``ilqr`` refinement's model and the ``legacy`` MPC's.
"""
from __future__ import annotations

import numpy as np

from validate.controllers.lqr import linearize_along
from validate.controllers.native import NativeExternal, NativeRollout, external_support, stage_bound
from validate.rollout import StopRules, simulate
from validate.sim import FD_EPS, Linearizer


class FeedbackPolicy:
    """The agent of one candidate: u_k = Un_k + α d_k + G_k (x_k − Xn_k)."""

    action_repeat = 1

    def __init__(self, Xn, Un, d, G, alpha):
        self.Xn, self.Un, self.d, self.G, self.alpha = Xn, Un, d, G, alpha

    def act(self, k, x, obs=None):
        return self.Un[k] + self.alpha * self.d[k] + self.G[k] @ (x - self.Xn[k])


class EnvDynamics:
    """Rollouts through :func:`validate.rollout.simulate` on ``env``; Jacobians from
    :class:`validate.sim.Linearizer` (step ``eps``) at every ``every``-th step."""

    def __init__(self, env, eps: float = FD_EPS, every: int = 1):
        self.env = env
        self.lin = Linearizer(env, eps=eps)
        self.every = int(every)

    def rollout(self, x0, Xn, Un, d, G, alpha, stop_above=None):
        """As :meth:`DirectDynamics.rollout`; ``stop_above`` is ignored (the legacy MPC's
        original algorithm simulates every candidate in full)."""
        env = self.env
        T, nv = Un.shape[0], env.model.nv
        env.reset(seed=0)
        env.set_state(x0[:nv], x0[nv:])
        run = simulate(env, FeedbackPolicy(Xn, Un, d, G, alpha), T, StopRules(fall="ignore"), record=False)
        if run.stop_reason is not None:
            return None, None
        return run.X, run.U

    def linearize(self, X, U):
        return linearize_along(self.lin, X, U, self.every)


class DirectDynamics:
    """The fast model of the MPC: rollouts straight on a private ``MjData`` of ``env``'s model
    (no Gymnasium step, no reward, no recording: ``mj_step``, or for the external-force variants
    the env's own ``substeps`` × ``mj_step1`` / ``contact.apply`` / ``mj_step2``, so the same
    physics as ``env.step``), and linearisations kept per absolute step and reused while the
    nominal stays near the point they were taken at. With ``native`` (default) the rollout loop
    and, on the external-force variants, the linearisation run in C (:mod:`.native`; the same
    steps to rounding) where the C code applies, the Python code otherwise.

    Reuse rule: step a (absolute, ``offset`` + window index) is re-linearised when it has no
    Jacobians yet or when the nominal (x, u) differs from the stored linearisation point by more
    than ``relinearize_tol`` in units of the tracking tolerances ``x_scale``, ``u_scale`` (max
    norm); ``relinearize_tol=None`` re-linearises every step every time. After the MPC shifts its
    window, only the new tail and the steps whose nominal moved are linearised again.

    Counters: ``rollout_s``, ``linearize_s`` (wall-clock), ``rollouts``, ``steps``,
    ``linearized``, ``reused``.
    """

    def __init__(self, env, n_steps: int, x_scale, u_scale, eps: float = FD_EPS,
                 relinearize_tol: float | None = None, centred: bool = True, native: bool = True):
        import mujoco

        self._mj = mujoco
        self.env = env
        self.m = env.model
        self.d = mujoco.MjData(self.m)
        self.external = bool(env.contact.external)
        self.apply = env.contact.apply
        self.substeps = int(env.substeps)
        self.lin = Linearizer(env, eps=eps, centred=centred, native=native)
        self.nv, self.nu = self.m.nv, self.m.nu
        nx = 2 * self.nv
        self.lo, self.hi = self.m.actuator_ctrlrange.T.copy()
        if not self.m.actuator_ctrllimited.all() or self.m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL:
            raise ValueError("DirectDynamics needs every actuator ctrllimited and MuJoCo's control clamping on")
        if self.m.na:
            raise ValueError("DirectDynamics does not support actuator activations")
        self._spec = mujoco.mjtState.mjSTATE_PHYSICS
        #: the MuJoCo-variant rollout loop in C (same steps, u_k to rounding) when the kernels
        #: compiled and libmujoco's mj_step was found; the Python loop otherwise
        # (the C loop writes (qpos, qvel) only: not with activations or other physics state)
        # the external-force variants' loop in C likewise (native.NativeExternal: the force law
        # and the substeps in C) where external_support allows it
        physics_is_qpos_qvel = self.m.nq + self.m.nv == mujoco.mj_stateSize(self.m, self._spec)
        if not (native and physics_is_qpos_qvel):
            self.native = False
        elif self.external:
            self.native = external_support(env.contact, self.m) is None
        else:
            self.native = NativeRollout.available()
        if not self.native:
            self._rollout_c = None
        elif self.external:
            self._rollout_c = NativeExternal(env.contact, self.m, self.d).rollout
        else:
            self._rollout_c = NativeRollout(self.m, self.d)
        self._warnings = [self.d.warning[i] for i in range(len(self.d.warning))]
        self.offset = 0
        self.tol = relinearize_tol
        self.inv_x, self.inv_u = 1.0 / np.asarray(x_scale, float), 1.0 / np.asarray(u_scale, float)
        self.Xl = np.full((n_steps, nx), np.nan)
        self.Ul = np.full((n_steps, self.nu), np.nan)
        self.A = np.zeros((n_steps, nx, nx))
        self.B = np.zeros((n_steps, nx, self.nu))
        self.rollout_s = self.linearize_s = 0.0
        self.rollouts = self.steps = self.linearized = self.reused = self.abandoned = 0

    def rollout(self, x0, Xn, Un, d, G, alpha, stop_above=None):
        """The closed-loop run u_k = Un_k + α d_k + G_k (x_k − Xn_k) from x0: (X (T+1, nx),
        U (T, nu)), or (None, None) when the simulation broke (MuJoCo warning, non-finite state).

        ``stop_above`` = (problem, J), for a line-search candidate: the C loops stop the run,
        and (None, None) is returned, once the stage cost of the steps so far exceeds J (with a
        1e-9 relative margin for the summation order). The stage costs are non-negative, so
        such a run's full cost exceeds J too and the line search would reject it: the decisions
        are those of the full run. The Python fallback simulates every run in full. Measured on
        the task-default plans under ``mujoco``: 93 % of the MPC's candidates are rejected
        (planar hopper), and a quarter of their steps (planar), a fifth (biped) come after that
        point; none for the 3D hopper, whose rejected runs lose only in the terminal cost."""
        import time

        t0 = time.perf_counter()
        mj, m, dd, nv = self._mj, self.m, self.d, self.nv
        T = Un.shape[0]
        # u_k = c_k + G_k x_k with c_k = Un_k + α d_k − G_k Xn_k; MuJoCo clamps ctrl to ctrlrange
        # itself (every actuator is ctrllimited, checked), so the box is applied to U afterwards
        c = Un + alpha * d - np.einsum("kij,kj->ki", G, Xn[:T])
        X = np.empty((T + 1, 2 * nv))
        U = np.empty((T, self.nu))
        X[0] = x0
        mj.mj_resetData(m, dd)
        dd.qpos[:] = x0[:nv]
        dd.qvel[:] = x0[nv:]
        ctrl = dd.ctrl
        step, step1, step2, apply, n = mj.mj_step, mj.mj_step1, mj.mj_step2, self.apply, self.substeps
        get_state, spec = mj.mj_getState, self._spec
        done = T
        if self.native:  # the same loop in C (validate/controllers/native.py), MuJoCo's own steps
            bound = None
            if stop_above is not None:  # `arrays` keeps what the bound points into alive
                problem, J = stop_above
                bound, arrays = stage_bound(T, 2 * nv, problem.Xr, problem.Ur, problem.Qk, problem.R,
                                            self.lo, self.hi, J * (1.0 + 1e-9))
            done = self._rollout_c(c, G, X, U, bound)
        elif self.external:
            for k in range(T):
                u = U[k] = c[k] + G[k] @ X[k]
                ctrl[:] = u
                for _ in range(n):
                    step1(m, dd)
                    apply(m, dd)
                    step2(m, dd)
                get_state(m, dd, X[k + 1], spec)
        else:
            for k in range(T):
                u = U[k] = c[k] + G[k] @ X[k]
                ctrl[:] = u
                step(m, dd)
                get_state(m, dd, X[k + 1], spec)
        self.rollouts += 1
        self.steps += done
        self.abandoned += done < T
        np.clip(U, self.lo, self.hi, out=U)
        ok = done == T and not any(w.number for w in self._warnings) and np.isfinite(X).all()
        self.rollout_s += time.perf_counter() - t0
        if not ok:
            return None, None
        return X, U

    def linearize(self, X, U):
        import time

        t0 = time.perf_counter()
        T = U.shape[0]
        idx = np.arange(self.offset, self.offset + T)
        if self.tol is None:
            need = np.ones(T, dtype=bool)
        else:
            dx = np.max(np.abs(X[:T] - self.Xl[idx]) * self.inv_x, axis=1)
            du = np.max(np.abs(U - self.Ul[idx]) * self.inv_u, axis=1)
            need = ~((dx <= self.tol) & (du <= self.tol))  # NaN (never linearised) → needed
        js = np.flatnonzero(need)
        if js.size:
            a = idx[js]
            self.A[a], self.B[a] = self.lin.many(X[js], U[js])
            self.Xl[a], self.Ul[a] = X[js], U[js]
        n = int(need.sum())
        self.linearized += n
        self.reused += T - n
        self.linearize_s += time.perf_counter() - t0
        return self.A[idx], self.B[idx]
