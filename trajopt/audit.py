"""Audit of a plan between its nodes: is the plan's own interpolant physical?

A transcription enforces the dynamics and the contact conditions only at its points (nodes
and, for Hermite-Simpson, interval midpoints). ``audit(plan)`` samples the plan's own
interpolant finely (``Trajectory.sample``: cubic Hermite state and quadratic control for
Hermite-Simpson) and measures what a physicist would check:

* **clearance** — the lowest foot over the whole plan (the deepest penetration, m);
* **off-ground force** — the largest contact force (N, and per robot weight W) where the
  interpolated foot is more than ``OFF_GROUND_GAP_M`` above the ground, and its impulse (N s);
* **flight momentum** — in every flight phase (all feet above ``OFF_GROUND_GAP_M`` on the
  fine grid) the CoM momentum change m Δv_com against the gravity impulse m g Δt; the
  unexplained part, divided by the mass, is a velocity (m/s);
* **friction cone** and **complementarity** at the nodes and, when the plan stores
  ``contact_force_mid``, at the interval midpoints: max(|λ_t| − μ λ_n, 0) and max(−λ_n, 0)
  in N; max(Φ, 0) λ_n / W in m (hard contact models only: the soft model's force at a
  distance is judged by the off-ground check).

The force between the points: for ``soft`` plans the contact law evaluated at the sampled
state (with the plan's final soft constants, meta ``soft_contact_params``); for other plans
the Lagrange quadratic through the node, midpoint and node forces (``contact_force_mid``), or
the linear one through the nodes when the plan has no midpoint forces.

Every limit is in :data:`THRESHOLDS`; ``passed`` is True when every check that applies holds.
"""
from __future__ import annotations

import casadi as ca
import numpy as np


#: the limits of the audit, one place (SI units)
THRESHOLDS = {
    "max_penetration_m": 0.01,          # deepest foot penetration anywhere on the interpolant
    "off_ground_gap_m": 0.005,          # a foot higher than this is off the ground
    "off_ground_force_per_weight": 0.05,  # largest contact force on an off-ground foot / W
    "flight_dv_mps": 0.01,              # |m Δv_com − m g Δt| / m over a flight phase
    "friction_cone_N": 1e-3,            # max(|λ_t| − μ λ_n, −λ_n, 0) at nodes and midpoints
    "complementarity_m": 1e-5,          # max(Φ, 0) λ_n / W at nodes and midpoints (hard models)
}
OFF_GROUND_GAP_M = THRESHOLDS["off_ground_gap_m"]
#: samples per interval of the fine grid (plus the nodes themselves)
SAMPLES_PER_INTERVAL = 20


def fine_times(t_nodes: np.ndarray, per_interval: int = SAMPLES_PER_INTERVAL) -> np.ndarray:
    """(per_interval (N − 1) + 1,) times: every node and per_interval − 1 points between."""
    s = np.arange(per_interval) / per_interval
    inner = (t_nodes[:-1, None] + s[None, :] * np.diff(t_nodes)[:, None]).ravel()
    return np.concatenate([inner, t_nodes[-1:]])


def interpolated_forces(plan, t: np.ndarray, q: np.ndarray, v: np.ndarray, robot, contact=None) -> np.ndarray:
    """(T, nc, 3) contact forces at times t (N), per the module docstring."""
    if contact is not None and plan.meta.get("contact") == "soft":
        F = np.asarray(contact.forces_fn.map(len(t))(q.T, v.T)).T
        return F.reshape(len(t), robot.nc, 3)
    from trajopt.schemes.base import _locate

    k, s, _ = _locate(plan.t, t)
    F0, F1 = plan.contact_force[k], plan.contact_force[k + 1]
    Fm = getattr(plan, "contact_force_mid", None)
    s3 = s[:, None, None]
    if Fm is None:
        return F0 + s3 * (F1 - F0)
    Fc = Fm[k]
    return 2 * (s3 - 0.5) * (s3 - 1) * F0 - 4 * s3 * (s3 - 1) * Fc + 2 * s3 * (s3 - 0.5) * F1


def _cone_violation(F: np.ndarray, mu: np.ndarray, axes) -> float:
    """max over points and contacts of max(|λ_t| − μ λ_n, −λ_n, 0), N. F (T, nc, 3)."""
    if F.size == 0:
        return 0.0
    fn = F[:, :, 2]
    worst = np.maximum(-fn, 0.0)
    for axis in axes:
        worst = np.maximum(worst, np.abs(F[:, :, axis]) - mu[None, :] * fn)
    return float(max(np.max(worst), 0.0))


def _flight_phases(t: np.ndarray, airborne: np.ndarray) -> list[tuple[int, int]]:
    """Index pairs (i, j), j > i, of the maximal runs of airborne samples."""
    phases, start = [], None
    for i, air in enumerate(airborne):
        if air and start is None:
            start = i
        if (not air or i == len(airborne) - 1) and start is not None:
            end = i if air else i - 1
            if end > start:
                phases.append((start, end))
            start = None
    return phases


class _Kinematics:
    """Vectorised CasADi functions of one robot: foot gaps, CoM velocity, soft forces."""

    def __init__(self, robot):
        q = ca.SX.sym("q", robot.nq)
        v = ca.SX.sym("v", robot.nv)
        com = robot.com(q)
        self.com_vel = ca.Function("com_vel", [q, v], [ca.jacobian(com, q) @ v]).expand()
        self.site_pos = robot.site_pos


def audit(plan, robot=None, per_interval: int = SAMPLES_PER_INTERVAL) -> dict:
    """Audit ``plan`` (a Trajectory) between its nodes; see the module docstring.

    Returns a JSON-ready dict: the measured values, ``flight_phases`` (start, end, Δv), the
    ``checks`` (value, limit, applies, passed each), ``thresholds`` and ``passed``.
    """
    from trajopt.model import RobotModel

    robot = robot or RobotModel.for_plan(plan.meta)
    W = robot.weight
    mass = float(np.sum(robot.mj.body_mass[1:]))
    gravity = np.asarray(robot.mj.opt.gravity, dtype=float)
    kin = _Kinematics(robot)
    contact_name = plan.meta.get("contact")
    hard = contact_name in ("hard_noslip", "hard_coulomb")
    soft = _soft_model(plan, robot) if contact_name == "soft" else None

    t = fine_times(plan.t, per_interval)
    q, v, _ = plan.sample(t)
    T = len(t)
    nc = robot.nc
    radii = np.array([c.radius for c in robot.contacts])
    mu = np.array([c.mu for c in robot.contacts])
    if nc:
        pos = np.asarray(kin.site_pos.map(T)(q.T)).T.reshape(T, nc, 3)
        if robot.terrain.flat:
            gaps = pos[:, :, 2] - radii[None, :]
        else:  # distance to the task scene's ground (assets.terrain)
            gaps = np.array([[robot.terrain.distance(p) for p in row] for row in pos]) - radii[None, :]
    else:
        gaps = np.full((T, 0), np.inf)
    F = interpolated_forces(plan, t, q, v, robot, soft) if nc else np.zeros((T, 0, 3))
    out = {"robot": plan.meta.get("robot"), "contact": contact_name, "scheme": plan.meta.get("scheme"),
           "samples": int(T), "has_midpoint_forces": getattr(plan, "contact_force_mid", None) is not None}

    # clearance
    if nc:
        i, c = np.unravel_index(np.argmin(gaps), gaps.shape)
        out["min_clearance_m"] = float(gaps[i, c])
        out["min_clearance_t_s"] = float(t[i])
    else:
        out["min_clearance_m"], out["min_clearance_t_s"] = None, None
    out["max_penetration_m"] = max(-out["min_clearance_m"], 0.0) if nc else 0.0

    # contact force on an off-ground foot
    off = gaps > OFF_GROUND_GAP_M
    fmag = np.linalg.norm(F, axis=2) if nc else np.zeros((T, 0))
    off_force = np.where(off, fmag, 0.0)
    if nc and np.any(off):
        i, c = np.unravel_index(np.argmax(off_force), off_force.shape)
        out["off_ground_force_N"] = float(off_force[i, c])
        out["off_ground_force_t_s"] = float(t[i])
        out["off_ground_gap_at_max_m"] = float(gaps[i, c])
    else:
        out["off_ground_force_N"], out["off_ground_force_t_s"], out["off_ground_gap_at_max_m"] = 0.0, None, None
    out["off_ground_force_per_weight"] = out["off_ground_force_N"] / W
    total_off = off_force.sum(axis=1)
    out["off_ground_impulse_Ns"] = float(np.trapezoid(total_off, t)) if T > 1 else 0.0

    # CoM momentum in flight
    vcom = np.asarray(kin.com_vel.map(T)(q.T, v.T)).T
    phases = []
    airborne = np.all(off, axis=1) if nc else np.ones(T, bool)
    for i, j in _flight_phases(t, airborne):
        dt = t[j] - t[i]
        dv = vcom[j] - vcom[i]
        unexplained = dv - gravity * dt
        phases.append({"t_start_s": float(t[i]), "t_end_s": float(t[j]),
                       "momentum_change_Ns": (mass * dv).tolist(),
                       "gravity_impulse_Ns": (mass * gravity * dt).tolist(),
                       "unexplained_dv_mps": float(np.linalg.norm(unexplained)),
                       "unexplained_dv_horizontal_mps": float(np.linalg.norm(unexplained[:2]))})
    out["flight_phases"] = phases
    out["flight_max_unexplained_dv_mps"] = max((p["unexplained_dv_mps"] for p in phases), default=0.0)

    # friction cone and complementarity at the nodes and midpoints
    Fm = getattr(plan, "contact_force_mid", None)
    axes = robot.tangent_axes
    node_gaps = np.array([robot.foot_heights(qk) for qk in plan.q]) if nc else np.zeros((plan.N, 0))
    out["friction_cone_violation_N"] = {"nodes": _cone_violation(plan.contact_force, mu, axes),
                                        "midpoints": _cone_violation(Fm, mu, axes) if Fm is not None else None}
    comp = {"nodes": float(np.max(np.maximum(node_gaps, 0) * plan.contact_force[:, :, 2], initial=0.0)) / W,
            "midpoints": None}
    if Fm is not None and nc:
        q_mid, _, _ = plan.sample((plan.t[:-1] + plan.t[1:]) / 2)
        mid_gaps = np.array([robot.foot_heights(qk) for qk in q_mid])
        comp["midpoints"] = float(np.max(np.maximum(mid_gaps, 0) * Fm[:, :, 2], initial=0.0)) / W
    out["complementarity_violation_m"] = comp

    def worst(d):
        return max(x for x in d.values() if x is not None)

    lim = THRESHOLDS
    checks = {
        "penetration": (out["max_penetration_m"], lim["max_penetration_m"], True),
        "off_ground_force": (out["off_ground_force_per_weight"], lim["off_ground_force_per_weight"], True),
        "flight_momentum": (out["flight_max_unexplained_dv_mps"], lim["flight_dv_mps"], True),
        "friction_cone": (worst(out["friction_cone_violation_N"]), lim["friction_cone_N"], True),
        "complementarity": (worst(comp), lim["complementarity_m"], hard),
    }
    out["checks"] = {name: {"value": float(value), "limit": float(limit), "applies": bool(applies),
                            "passed": bool(value <= limit) or not applies}
                     for name, (value, limit, applies) in checks.items()}
    out["thresholds"] = dict(THRESHOLDS)
    out["failed_checks"] = [n for n, c in out["checks"].items() if not c["passed"]]
    out["passed"] = not out["failed_checks"]
    return out


def first_flight_drift(plan, robot=None, force_threshold_N: float = 1.0,
                       per_interval: int = SAMPLES_PER_INTERVAL) -> tuple[float, float]:
    """(drift m, end of the first flight s): the largest deviation of the CoM's horizontal path
    on the plan's interpolant from its start state's ballistic line, x_com(t_0) + ẋ_com(t_0)(t − t_0)
    (and y in 3D), from t_0 until the interpolated contact force first exceeds
    ``force_threshold_N`` — at a node, a midpoint or between them (the same interpolated force
    as :func:`audit`). Nothing but gravity acts before that, so the drift measures how far the
    transcription's own motion breaks momentum conservation in the air."""
    from trajopt.model import RobotModel

    robot = robot or RobotModel.for_plan(plan.meta)
    kin = _Kinematics(robot)
    soft = _soft_model(plan, robot) if plan.meta.get("contact") == "soft" else None
    t = fine_times(plan.t, per_interval)
    q, v, _ = plan.sample(t)
    F = interpolated_forces(plan, t, q, v, robot, soft)
    touching = np.flatnonzero(np.any(F[:, :, 2] > force_threshold_N, axis=1))
    end = int(touching[0]) if touching.size else len(t)
    if end < 2:
        return 0.0, float(t[0])
    T = end
    com = np.asarray(robot.com.map(T)(q[:T].T)).T
    vcom0 = np.asarray(kin.com_vel(q[0], v[0])).ravel()
    axes = list(robot.tangent_axes)
    line = com[0, axes] + (t[:T, None] - t[0]) * vcom0[axes]
    return float(np.max(np.linalg.norm(com[:, axes] - line, axis=1))), float(t[T - 1])


def _soft_model(plan, robot):
    """The plan's soft contact model (its final constants when the solve stiffened them),
    with ``forces_fn(q, v) -> (3 nc,)``."""
    from trajopt.contact.soft import SoftContact

    model = SoftContact(robot)
    params = plan.meta.get("soft_contact_params")
    if params and any(abs(params[k] - model.constants()[k]) > 1e-12 * abs(model.constants()[k])
                      for k in ("f0", "kappa")):  # a stiffened plan's own constants
        model.set_constants(**params)
    q = ca.SX.sym("q", robot.nq)
    v = ca.SX.sym("v", robot.nv)
    model.forces_fn = ca.Function("soft_forces", [q, v], [model.forces(q, v, ca.SX.zeros(0))])
    return model


def summary_line(result: dict) -> str:
    """One line for a terminal: verdict and the measured values."""
    verdict = "passed" if result["passed"] else f"FAILED ({', '.join(result['failed_checks'])})"
    c = result["checks"]
    return (f"audit {verdict}: penetration {100 * c['penetration']['value']:.2f} cm, off-ground force "
            f"{result['off_ground_force_N']:.3g} N ({c['off_ground_force']['value']:.3g} W), flight Δv "
            f"{c['flight_momentum']['value']:.3g} m/s, friction cone {c['friction_cone']['value']:.2g} N, "
            f"complementarity {c['complementarity']['value']:.2g} m")
