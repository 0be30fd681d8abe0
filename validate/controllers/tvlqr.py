"""``tvlqr``: time-varying LQR along the plan on the simulator's own linearisation.

At every simulation step k (2 ms) the applied control is

    u_k = clip( u_plan(t_k) − K_k (x_k − x_plan(t_k)) ),     x = (qpos, qvel)  (nq == nv)

Built from the shared pieces: the tracking weights of :mod:`.tracking` (CoM tracking, Bryson
tolerances, ``terminal_scale`` 10), the linearisation and Riccati recursion of :mod:`.lqr`, and the
gain cache of :mod:`.gain_cache`.

Linearisation. ``A_k, B_k`` of one simulation step of *the replay's own simulator variant*, taken
at the planned state and control ``(x_plan(t_k), u_plan(t_k))``:
``mujoco.mjd_transitionFD(m, d, 1e-6, True, A, B, None, None)`` for the MuJoCo variants; for the
external-force variants (``smooth``, ``spring_damper``), whose ground force MuJoCo cannot
differentiate (it lives in ``xfrc_applied``/``qfrc_applied``), a centred finite difference of the
full env step *including* that force (:class:`validate.sim.Linearizer`; equal to
``mjd_transitionFD`` on a MuJoCo variant, tested). ``every = k`` linearises every k-th step and
holds the Jacobians in between (default 1: every step).

Gains are computed once per (plan, robot, variant, step, weights) and cached in memory
(:data:`validate.controllers.gain_cache.GAINS`, 64 entries); ``describe()`` reports the
linearisation time and whether the gains came from the cache.
"""
from __future__ import annotations

import time


from validate.controllers.base import Controller
from validate.controllers.gain_cache import GAINS, clear_cache, plan_fingerprint
from validate.controllers.lqr import linearize_along, riccati
from validate.controllers.tracking import DEFAULT_WEIGHTS, TRACK, TrackingCost, weight_matrices
from validate.sim import FD_EPS, Linearizer


def check_lqr_options(name: str, every, eps, track, weights) -> TrackingCost:
    """Validate the options every LQR-based tracker takes; the tracking cost they name."""
    unknown = set(weights) - set(DEFAULT_WEIGHTS)
    if unknown:
        raise ValueError(f"unknown {name} weights {sorted(unknown)}; allowed: {', '.join(DEFAULT_WEIGHTS)}")
    if int(every) != every or every < 1:
        raise ValueError(f"{name} every must be a positive integer, got {every!r}")
    if not (eps > 0):
        raise ValueError(f"{name} eps must be positive, got {eps!r}")
    if track not in TRACK:
        raise ValueError(f"{name} track must be one of {', '.join(TRACK)}, got {track!r}")
    return TrackingCost(dict(weights), track)


def tvlqr_gains(env, X_ref, U_ref, cost: TrackingCost, every: int = 1, eps: float = FD_EPS, Qk=None, Qf=None):
    """(K (T, nu, nx), P (T+1, nx, nx)) of the LQR along (X_ref, U_ref) (T steps) on ``env``'s
    linearisation with ``cost``'s weights (or the given per-step Q_k and terminal Q_f)."""
    if Qk is None:
        Qk, R, Qf = cost.matrices(env.model, X_ref, env.dt)
    else:
        R = weight_matrices(env.model, cost.weights, env.dt)[1]
    A, B = linearize_along(Linearizer(env, eps=eps), X_ref, U_ref, every)
    return riccati(A, B, Qk, R, Qf)


class TVLQR(Controller):
    name = "tvlqr"

    def __init__(self, every: int = 1, eps: float = FD_EPS, track: str = "com", **weights):
        self.cost = check_lqr_options(self.name, every, eps, track, weights)
        self.every = int(every)
        self.eps = float(eps)
        self.linearization_time_s = 0.0
        self.cached = False

    def cache_key(self, plan, env, t) -> tuple:
        return (plan_fingerprint(plan), env.robot, env.sim_contact, float(env.dt), len(t),
                float(t[0]), self.every, self.eps) + self.cost.key()

    def prepare(self, plan, env, t, X_ref, U_ref):
        super().prepare(plan, env, t, X_ref, U_ref)
        key = self.cache_key(plan, env, t)
        hit = GAINS.get(key)
        if hit is not None:
            self.K, self.linearization_time_s, self.cached = hit["K"], hit["time"], True
            return
        t0 = time.perf_counter()
        self.K = tvlqr_gains(env, X_ref, U_ref, self.cost, self.every, self.eps)[0]
        self.linearization_time_s = time.perf_counter() - t0
        self.cached = False
        GAINS.put(key, {"K": self.K, "time": self.linearization_time_s})

    def track_reference(self, X_ref, U_ref, K) -> None:
        """Track (X_ref, U_ref) with the gains K (set by a controller that built them itself)."""
        self.X_ref, self.U_ref, self.K = X_ref, U_ref, K

    def control(self, k, x):
        return self.U_ref[k] - self.K[k] @ (x - self.X_ref[k])

    def describe(self):
        return {"every": self.every, "eps": self.eps, "track": self.cost.track, "weights": self.cost.weights,
                "linearization_time_s": self.linearization_time_s, "cached": self.cached}


__all__ = ["TVLQR", "DEFAULT_WEIGHTS", "clear_cache", "tvlqr_gains", "check_lqr_options"]
