"""``tvlqr``: time-varying LQR along the plan on the simulator's own linearisation.

At every simulation step k (2 ms) the applied control is

    u_k = clip( u_plan(t_k) − K_k (x_k − x_plan(t_k)) ),     x = (qpos, qvel)  (nq == nv)

Linearisation. ``A_k, B_k`` (2nv × 2nv, 2nv × nu) of one simulation step of *the replay's own
simulator variant*, taken at the planned state and control ``(x_plan(t_k), u_plan(t_k))``:
``mujoco.mjd_transitionFD`` (centred, ε = 1e-6) for the MuJoCo variants, and for the
external-force variants (``smooth``, ``spring_damper``), whose ground force MuJoCo cannot
differentiate, a centred finite difference of the full env step including that force
(:class:`validate.sim.Linearizer`). With ``every = k`` the Jacobians are computed every k-th
step and held in between (default 1: every step).

Riccati. Backwards from ``P_T = Q_f``:

    K_k = (R + B_kᵀ P_{k+1} B_k)⁻¹ B_kᵀ P_{k+1} A_k
    P_k = Q + A_kᵀ P_{k+1} (A_k − B_k K_k)

with diagonal per-step weights from Bryson's rule on *tolerated* errors (times the step dt, so
the tuning does not depend on dt):

    Q = dt · diag(1/δx²),  R = dt · diag(1/δu²),  Q_f = ``terminal_scale`` · Q / dt

=========================  =======================  ==========================================
entry                      tolerance δ (default)     note
=========================  =======================  ==========================================
base position (slides)     ``base_pos`` 0.05 m
base angles (hinges)       ``base_angle`` 0.1 rad
joint positions            ``joint_pos`` 0.2 (rad or m)  joint angles / leg length
base velocities            ``base_vel`` 0.5 (m/s, rad/s)
joint velocities           ``joint_vel`` 2.0 (rad/s, m/s)
motor control              ``motor`` × half-range    ``motor`` = 0.5
position-actuator control  ``position`` × half-range ``position`` = 0.05 (the series-spring
                                                      motor position; its force k_l·δu is large)
=========================  =======================  ==========================================

Gains are computed once per (plan, variant, weights, step) and cached in memory.
"""
from __future__ import annotations

import hashlib
import json
import time
from collections import OrderedDict

import mujoco
import numpy as np

from validate.controllers.base import Controller
from validate.sim import FD_EPS, Linearizer

DEFAULT_WEIGHTS = {"base_pos": 0.05, "base_angle": 0.1, "joint_pos": 0.2, "base_vel": 0.5,
                   "joint_vel": 2.0, "motor": 0.5, "position": 0.05, "terminal_scale": 10.0}

_CACHE: "OrderedDict[tuple, dict]" = OrderedDict()
_CACHE_SIZE = 64


def plan_fingerprint(plan) -> str:
    """sha1 over the plan's arrays and metadata (the gain cache key)."""
    h = hashlib.sha1()
    for key in ("t", "q", "v", "a", "u"):
        h.update(np.ascontiguousarray(getattr(plan, key)).tobytes())
    if plan.u_mid is not None:
        h.update(np.ascontiguousarray(plan.u_mid).tobytes())
    h.update(json.dumps(plan.meta, sort_keys=True, default=str).encode())
    return h.hexdigest()


def clear_cache() -> None:
    _CACHE.clear()


def weight_matrices(model, weights: dict, dt: float):
    """(Q (2nv, 2nv), R (nu, nu), Q_f (2nv, 2nv)) of the table in the module docstring."""
    w = {**DEFAULT_WEIGHTS, **weights}
    nv = model.nv
    base = set(int(model.jnt_dofadr[j]) for j in range(model.njnt) if int(model.jnt_bodyid[j]) == 1)
    qtol, vtol = np.zeros(nv), np.zeros(nv)
    for j in range(model.njnt):
        dof = int(model.jnt_dofadr[j])
        slide = int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_SLIDE)
        if dof in base:
            qtol[dof] = w["base_pos"] if slide else w["base_angle"]
            vtol[dof] = w["base_vel"]
        else:
            qtol[dof] = w["joint_pos"]
            vtol[dof] = w["joint_vel"]
    lo, hi = model.actuator_ctrlrange.T
    half = (hi - lo) / 2
    position = model.actuator_biastype == int(mujoco.mjtBias.mjBIAS_AFFINE)
    utol = half * np.where(position, w["position"], w["motor"])
    Q = np.diag(np.concatenate((1 / qtol**2, 1 / vtol**2))) * dt
    R = np.diag(1 / utol**2) * dt
    return Q, R, Q * (w["terminal_scale"] / dt)


def riccati(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, Qf: np.ndarray) -> np.ndarray:
    """Gains K (T, nu, nx) of the finite-horizon discrete LQR over A (T, nx, nx), B (T, nx, nu)."""
    T = A.shape[0]
    K = np.zeros((T, B.shape[2], A.shape[1]))
    P = Qf.copy()
    for k in range(T - 1, -1, -1):
        Ak, Bk = A[k], B[k]
        PB = P @ Bk
        K[k] = np.linalg.solve(R + Bk.T @ PB, PB.T @ Ak)
        P = Q + Ak.T @ P @ (Ak - Bk @ K[k])
        P = 0.5 * (P + P.T)
    return K


class TVLQR(Controller):
    name = "tvlqr"

    def __init__(self, every: int = 1, eps: float = FD_EPS, **weights):
        unknown = set(weights) - set(DEFAULT_WEIGHTS)
        if unknown:
            raise ValueError(f"unknown tvlqr weights {sorted(unknown)}; allowed: {', '.join(DEFAULT_WEIGHTS)}")
        if int(every) != every or every < 1:
            raise ValueError(f"tvlqr every must be a positive integer, got {every!r}")
        if not (eps > 0):
            raise ValueError(f"tvlqr eps must be positive, got {eps!r}")
        self.every = int(every)
        self.eps = float(eps)
        self.weights = {**DEFAULT_WEIGHTS, **{k: float(v) for k, v in weights.items()}}
        self.linearization_time_s = 0.0
        self.cached = False

    def prepare(self, plan, env, t, X_ref, U_ref):
        super().prepare(plan, env, t, X_ref, U_ref)
        key = (plan_fingerprint(plan), env.robot, env.sim_contact, float(env.dt), len(t),
               float(t[0]), self.every, self.eps, tuple(sorted(self.weights.items())))
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
            self.K, self.linearization_time_s, self.cached = hit["K"], hit["time"], True
            return
        t0 = time.perf_counter()
        self.K = self.compute_gains(env, X_ref, U_ref)
        self.linearization_time_s = time.perf_counter() - t0
        self.cached = False
        _CACHE[key] = {"K": self.K, "time": self.linearization_time_s}
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)

    def linearize(self, env, X_ref, U_ref):
        """(A (T, nx, nx), B (T, nx, nu)) along the reference, every ``self.every`` steps."""
        lin = Linearizer(env, eps=self.eps)
        T = X_ref.shape[0]
        A = np.zeros((T, lin.nx, lin.nx))
        B = np.zeros((T, lin.nx, lin.nu))
        for k in range(T):
            if k % self.every == 0:
                Ak, Bk = lin(X_ref[k], U_ref[k])
            A[k], B[k] = Ak, Bk
        return A, B

    def compute_gains(self, env, X_ref, U_ref):
        A, B = self.linearize(env, X_ref, U_ref)
        Q, R, Qf = weight_matrices(env.model, self.weights, env.dt)
        return riccati(A, B, Q, R, Qf)

    def control(self, k, x):
        return self.U_ref[k] - self.K[k] @ (x - self.X_ref[k])

    def describe(self):
        return {"every": self.every, "eps": self.eps, "weights": self.weights,
                "linearization_time_s": self.linearization_time_s, "cached": self.cached}
