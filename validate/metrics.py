"""Mismatch metrics of a simulated run against its plan and its task goal.

:func:`rollout_metrics` works on any simulated :class:`Trajectory` (a replay, or a policy
rollout recorded with :class:`validate.sim.Recorder`); with ``plan=None`` the plan-relative
entries are ``None``. Definitions (SI units; "base position" = the root body's slide dofs:
x, z for the planar robots, x, y, z for hopper3d):

======================  ===============================================================
key                     definition
======================  ===============================================================
final_goal_error_m      ‖q_goal_dofs(t_end) − goal‖ at the last simulated sample
base_rmse_m             √ mean_k ‖p_base,sim(t_k) − p_base,plan(t_k)‖²
state_rmse              √ mean_k ‖x_sim(t_k) − x_plan(t_k)‖², x = (qpos, qvel) unweighted (mixed
                        units m, rad, m/s, rad/s)
time_to_divergence_s    first t_k with ‖p_base,sim − p_base,plan‖ > ``DIVERGENCE_THRESHOLD_M``
                        (0.25 m), or the time the simulation had to stop (NaN, MuJoCo warning,
                        fall), whichever is first; ``None`` if neither happens
max_penetration_m       max over samples and feet of max(0, −Φ), Φ = foot-sphere bottom height
foot_slip_m             Σ over steps with the foot in contact at both ends of the horizontal
                        displacement of the foot site, summed over feet
mujoco_warnings         MuJoCo warnings raised during the run (from the trajectory's meta)
success                 final_goal_error_m ≤ ``SUCCESS_RADIUS_M`` (0.05 m) **and standing** at the
                        end: the run reached the end of its horizon without stopping, the last
                        state is not fallen by the environment's rule (torso height, tilt), at
                        least one foot in contact, base speed ≤ ``STANDING_SPEED`` (0.25 m/s)
touchdowns_sim_s        times where a foot goes from flight to contact (any foot)
touchdowns_plan_s       the same on the plan, sampled at the simulation's step
touchdown_error_s       mean |t_sim,i − t_plan,i| over the first min(n_sim, n_plan) touch-downs
flight_com_drift_m      the report's physical-consistency check: in every flight phase (no foot
                        in contact, ≥ ``MIN_FLIGHT_S``) the horizontal CoM must move on a
                        straight line, x_c(t) = x_c(t₀) + ẋ_c(t₀)(t − t₀); the max deviation, m
plan_flight_com_drift_m the same on the plan
======================  ===============================================================

Contact ⇔ Φ ≤ ``CONTACT_GAP_M`` (1 mm) — the same geometric test for plan and simulation, so
a soft plan that pushes on its foot from above the ground (the softplus acts at a distance)
shows up as flight-phase drift, as in the report.
"""
from __future__ import annotations

import math
from functools import lru_cache

import mujoco
import numpy as np

import assets
from assets.mjcf_spec import base_slide_dofs
from assets.tasks import get_task, task_scene

DIVERGENCE_THRESHOLD_M = 0.25
#: the goal tolerance of every task (``Task.goal_tolerance``), m; success is judged per task
SUCCESS_RADIUS_M = 0.05
STANDING_SPEED = 0.25
CONTACT_GAP_M = 1e-3
MIN_FLIGHT_S = 0.02

#: keys of ``replay --json`` (docs/ARCHITECTURE.md), in order
JSON_KEYS = ("plan", "controller", "sim_contact", "success", "final_goal_error_m", "base_rmse_m",
             "state_rmse", "time_to_divergence_s", "max_penetration_m", "foot_slip_m", "mujoco_warnings")


class Kinematics:
    """Foot gaps, foot positions and CoM of a robot from ``qpos``/``qvel`` samples (the MJCF's
    plain model; MuJoCo's forward kinematics)."""

    def __init__(self, robot: str, scene: str | None = None):
        from assets.terrain import Terrain
        from envs.contact_variants import foot_geom_ids, foot_site_ids

        self.robot = robot
        self.model = mujoco.MjModel.from_xml_path(str(assets.mjcf_path(robot, scene)))
        #: the task scene's ground: gaps are distances to it (the flat floor: z − radius)
        self.terrain = Terrain.from_model(self.model)
        self.data = mujoco.MjData(self.model)
        self.sites = foot_site_ids(self.model)
        self.radius = self.model.geom_size[foot_geom_ids(self.model), 0].copy()
        self.base_dofs = base_slide_dofs(self.model)
        self.mass = float(self.model.body_subtreemass[0])

    def evaluate(self, q: np.ndarray, v: np.ndarray | None = None):
        """(feet (T, nf, 3) site positions, gaps (T, nf), com (T, 3), com_vel (T, 3) or None)."""
        m, d = self.model, self.data
        T = q.shape[0]
        feet = np.zeros((T, len(self.sites), 3))
        com = np.zeros((T, 3))
        comv = np.zeros((T, 3)) if v is not None else None
        for k in range(T):
            d.qpos[:] = q[k]
            if v is not None:
                d.qvel[:] = v[k]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            feet[k] = d.site_xpos[self.sites]
            com[k] = d.subtree_com[0]
            if v is not None:
                mujoco.mj_comVel(m, d)
                mujoco.mj_subtreeVel(m, d)
                comv[k] = d.subtree_linvel[0]
        if self.terrain.flat:
            gaps = feet[:, :, 2] - self.radius
        else:
            gaps = np.array([[self.terrain.distance(p) for p in row] for row in feet]) - self.radius
        return feet, gaps, com, comv


@lru_cache(maxsize=None)
def kinematics(robot: str, scene: str | None = None) -> Kinematics:
    return Kinematics(robot, scene)


# --------------------------------------------------------------------------- pieces
def fallen(robot: str, qpos: np.ndarray) -> bool:
    """The environments' fall rule (``Task.fallen``) on one qpos."""
    return bool(get_task(robot).fallen(qpos))


def plan_stance_phases(plan, gap_m: float = 5e-3, min_s: float = 0.04,
                       min_force_N: float | None = None) -> list[list[tuple[float, float]]]:
    """Per foot, the (start, end) times (s) of a plan's stance phases: the foot within ``gap_m``
    of its task scene's ground for at least ``min_s``, on the plan's own interpolant every 2 ms
    (the harder tasks' flight and step counts). With ``min_force_N`` the foot must also carry at
    least that normal force (the plan's node forces, linear in between): a hard-contact foot that
    skims the ground within ``gap_m`` without load is then in flight."""
    t = np.arange(plan.t[0], plan.t[-1], 2e-3)
    q, v, _ = plan.sample(t)
    robot = plan.meta["robot"]
    _, gaps, _, _ = kinematics(robot, task_scene(robot, plan.meta.get("task"))).evaluate(q, v)
    phases = []
    for f in range(gaps.shape[1]):
        on = gaps[:, f] <= gap_m
        if min_force_N is not None:
            on &= np.interp(t, plan.t, np.linalg.norm(plan.contact_force[:, f], axis=1)) >= min_force_N
        edges = np.flatnonzero(np.diff(np.concatenate(([0], on.astype(int), [0]))))
        runs = [(float(t[a]), float(t[min(b, len(t) - 1)])) for a, b in zip(edges[::2], edges[1::2])]
        phases.append([(a, b) for a, b in runs if b - a >= min_s])
    return phases


def _stance_feet(plan, stances) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Per foot and stance phase, the foot's horizontal position (goal axes: x[, y]) where the
    phase starts and where it ends, on the plan's interpolant, m."""
    robot = plan.meta["robot"]
    task = get_task(robot, plan.meta.get("task"))
    kin = kinematics(robot, task.scene)
    horizontal = list(range(len(task.goal_dofs)))
    out = []
    for f, phases in enumerate(stances):
        ends = []
        for a, b in phases:
            q, v, _ = plan.sample(np.array([a, b]))
            feet = kin.evaluate(q, v)[0][:, f, horizontal]
            ends.append((feet[0], feet[1]))
        out.append(ends)
    return out


def footstep_sequence(plan, stances, min_step_m: float = 0.05, names: str = "LR") -> str:
    """The plan's footsteps in time order, one letter per foot (left, right for the biped): a
    stance phase (``stances`` from :func:`plan_stance_phases`) whose touch-down point is at least
    ``min_step_m`` (horizontally) from where the same foot last stood — so a foot that bounces or
    chatters on one foothold makes one step, not several. "RLRL" alternates."""
    ends = _stance_feet(plan, stances)
    events = sorted((a, f, i) for f, phases in enumerate(stances) for i, (a, _) in enumerate(phases))
    last: dict[int, np.ndarray] = {}
    out = []
    for _, f, i in events:
        down, up = ends[f][i]
        if f not in last or np.linalg.norm(down - last[f]) >= min_step_m:
            out.append(names[f])
        last[f] = up  # where the foot left the ground (a soft foot may have slid)
    return "".join(out)


def alternations(sequence: str) -> int:
    """How many consecutive footsteps of a :func:`footstep_sequence` change feet."""
    return sum(a != b for a, b in zip(sequence, sequence[1:]))


def plan_stance_slips(plan, stances) -> list[list[float]]:
    """Per foot and stance phase (from :func:`plan_stance_phases`), how far the foot moves
    horizontally between the phase's start and end on the plan's interpolant, m: 0 for a planted
    foot; a soft contact's smooth friction lets a plan skate."""
    return [[float(np.linalg.norm(up - down)) for down, up in foot] for foot in _stance_feet(plan, stances)]


def plan_flight_count(plan, stances, min_s: float = 0.04) -> int:
    """Flight phases of a plan: the gaps of ≥ ``min_s`` before, between and after the union of
    all feet's ``stances`` (from :func:`plan_stance_phases`)."""
    merged: list[list[float]] = []
    for a, b in sorted(s for foot in stances for s in foot):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    edges = [plan.t[0]] + [x for span in merged for x in span] + [plan.t[-1]]
    return sum(1 for a, b in zip(edges[::2], edges[1::2]) if b - a >= min_s)


def touchdowns(t: np.ndarray, contact: np.ndarray) -> list[float]:
    """Times where any foot goes from flight (False) to contact (True); contact (T, nf)."""
    out = []
    for f in range(contact.shape[1]):
        c = contact[:, f]
        out += [float(t[k]) for k in range(1, len(c)) if c[k] and not c[k - 1]]
    return sorted(out)


def foot_slip(feet: np.ndarray, contact: np.ndarray) -> float:
    """Σ horizontal foot displacement over steps in contact at both ends, m."""
    both = contact[1:] & contact[:-1]  # (T-1, nf)
    step = np.linalg.norm(np.diff(feet[:, :, :2], axis=0), axis=2)
    return float(np.sum(step[both]))


def flight_com_drift(t: np.ndarray, com: np.ndarray, comv: np.ndarray, contact: np.ndarray,
                     horizontal: tuple[int, ...]) -> float | None:
    """Max deviation of the horizontal CoM from the ballistic straight line in flight, m
    (None when the run has no flight phase of at least MIN_FLIGHT_S)."""
    flight = ~np.any(contact, axis=1)
    worst, k, T = None, 0, len(t)
    while k < T:
        if not flight[k]:
            k += 1
            continue
        j = k
        while j + 1 < T and flight[j + 1]:
            j += 1
        if t[j] - t[k] >= MIN_FLIGHT_S:
            idx = list(horizontal)
            line = com[k, idx] + comv[k, idx] * (t[k:j + 1, None] - t[k])
            dev = float(np.max(np.linalg.norm(com[k:j + 1, idx] - line, axis=1)))
            worst = dev if worst is None else max(worst, dev)
        k = j + 1
    return worst


def _finite_or_none(x):
    return None if x is None or not math.isfinite(x) else float(x)


# --------------------------------------------------------------------------- main entry
def rollout_metrics(sim_traj, robot: str, goal=None, plan=None,
                    divergence_threshold_m: float = DIVERGENCE_THRESHOLD_M) -> dict:
    """All metrics of the module table for a simulated trajectory.

    Args:
        sim_traj: the simulated :class:`Trajectory` (samples at the simulation's steps). Its
            ``meta`` may carry ``mujoco_warnings`` (int), ``stopped`` (bool) and
            ``stop_time_s`` / ``stop_reason`` (set by :func:`validate.replay.replay`).
        robot: robot name; goal: the task goal (None: the task's default, or the plan's).
        plan: the planned :class:`Trajectory`, or None for a policy rollout.
    """
    task = get_task(robot, (plan.meta if plan is not None else sim_traj.meta).get("task"))
    if goal is None and plan is not None:
        goal = plan.meta.get("goal")
    goal = task.check_goal(goal)
    kin = kinematics(robot, task.scene)
    t, q, v = sim_traj.t, sim_traj.q, sim_traj.v
    feet, gaps, com, comv = kin.evaluate(q, v)
    contact = gaps <= CONTACT_GAP_M
    horizontal = tuple(range(len(task.goal_dofs)))  # world axes the robot travels along: x[, y]
    meta = sim_traj.meta or {}
    stopped = bool(meta.get("stopped", False))
    out: dict = {}
    out["final_goal_error_m"] = float(np.linalg.norm(q[-1, list(task.goal_dofs)] - goal))
    base_speed = float(np.linalg.norm(v[-1, kin.base_dofs]))
    standing = (not stopped) and not task.fallen(q[-1]) and bool(np.any(contact[-1])) \
        and base_speed <= STANDING_SPEED
    out["success"] = bool(out["final_goal_error_m"] <= task.goal_tolerance and standing)
    out["standing"] = standing
    out["max_penetration_m"] = float(max(0.0, -float(np.min(gaps))))
    out["foot_slip_m"] = foot_slip(feet, contact)
    out["mujoco_warnings"] = int(meta.get("mujoco_warnings", 0))
    out["touchdowns_sim_s"] = touchdowns(t, contact)
    out["flight_com_drift_m"] = flight_com_drift(t, com, comv, contact, horizontal)
    stop_t = meta.get("stop_time_s") if stopped else None
    out["t_end_s"] = float(t[-1])
    out["stopped"] = stopped
    out["stop_reason"] = meta.get("stop_reason")
    if plan is None:
        out.update(base_rmse_m=None, state_rmse=None, touchdowns_plan_s=None, touchdown_error_s=None,
                   plan_flight_com_drift_m=None, time_to_divergence_s=_finite_or_none(stop_t))
        return out
    qp, vp, _ = plan.sample(t)
    eb = np.linalg.norm(q[:, kin.base_dofs] - qp[:, kin.base_dofs], axis=1)
    ex = np.linalg.norm(np.concatenate((q - qp, v - vp), axis=1), axis=1)
    out["base_rmse_m"] = float(np.sqrt(np.mean(eb**2)))
    out["state_rmse"] = float(np.sqrt(np.mean(ex**2)))
    above = np.flatnonzero(eb > divergence_threshold_m)
    cand = [float(t[above[0]])] if above.size else []
    if stop_t is not None:
        cand.append(float(stop_t))
    out["time_to_divergence_s"] = min(cand) if cand else None
    # the plan over its whole horizon at the simulation's step, for its own contact events
    dt = float(np.median(np.diff(t))) if len(t) > 1 else plan.duration
    tp = plan.step_times(dt)
    qpp, vpp, _ = plan.sample(tp)
    pfeet, pgaps, pcom, pcomv = kin.evaluate(qpp, vpp)
    pcontact = pgaps <= CONTACT_GAP_M
    out["touchdowns_plan_s"] = touchdowns(tp, pcontact)
    n = min(len(out["touchdowns_plan_s"]), len(out["touchdowns_sim_s"]))
    out["touchdown_error_s"] = (float(np.mean(np.abs(np.array(out["touchdowns_sim_s"][:n])
                                                     - np.array(out["touchdowns_plan_s"][:n]))))
                                if n else None)
    out["plan_flight_com_drift_m"] = flight_com_drift(tp, pcom, pcomv, pcontact, horizontal)
    return out
