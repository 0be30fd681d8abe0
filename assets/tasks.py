"""The report's tasks as plain data, shared by the environments and the planner.

Neither gymnasium nor casadi is imported here: ``envs`` (reward) and ``trajopt`` (cost)
both read the same weights, so the environment's return and the planner's cost are the
same quadratic goal cost of the report (its Results chapter):

    J = (x(t_f) - x_goal)^T H (x(t_f) - x_goal) + ∫_0^t_f (x(t) - x_goal)^T Q (x(t) - x_goal) dt

with x = (q, v) in MuJoCo's qpos/qvel order, plus an optional control-effort term
``r_effort * Σ (u_i / s_i)²`` with ``s_i`` the half-width of actuator i's control range.

Heights: ``initial_height`` is the clearance of the foot (sphere bottom) above the floor
at t = 0, in m. All positions in m, angles in rad.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from assets import ROBOTS


@dataclass(frozen=True)
class Task:
    """One task of one robot.

    Attributes:
        robot: robot name (``planar_hopper``, ``hopper3d``, ``biped``).
        name: task name.
        q_start: (nq,) start configuration with the foot/feet at ``default_height`` clearance.
        q_stand: (nq,) standing configuration at the origin (base x, y = 0); the goal state is
            this shifted by the goal in x (and y), with zero velocity.
        goal: default goal of the base, (1,) x for planar robots or (2,) x, y for hopper3d, m.
        goal_dofs: indices of the qpos entries the goal sets (rootx[, rooty]).
        height_dof: index of the base-height slide (rootz).
        default_height: default foot clearance at t = 0, m.
        foot_clearance_at_zero: foot clearance when rootz = 0 in ``q_start`` (so that
            rootz = height - foot_clearance_at_zero), m.
        duration: default horizon, s.
        nodes: default number of transcription nodes.
        q_weight, v_weight: diagonal of Q for positions and velocities, (nq,), (nv,).
        terminal_scale: H = terminal_scale * Q.
        r_effort: weight of the normalised control effort (per second).
        r_rate: planner only: weight of the normalised control rate Σ (Δu/s)²/ΔT. It keeps
            the optimal controls from chattering between nodes, which is where a coarse
            transcription stops being physical (measured on the planar hop, Hermite-Simpson:
            flight-phase CoM drift 5.5 mm without it, 0.8 mm with 1e-3 at N = 60).
        goal_range: allowed goal distance per goal axis (min, max), m.
        base_bounds: {qpos index: (lower, upper)} extra bounds the planner keeps (torso above
            the floor, torso upright): the task's notion of "not fallen", shared with the env.
        goal_tolerance: a plan (and a replay) has reached the goal when its final base
            position is within this distance of it, m.
        tilt_dofs: qpos indices of the base's tilt angles (pitch; roll and pitch for hopper3d).
        min_torso_height, max_tilt: the fall rule (:meth:`fallen`): base height below this, m,
            or the torso's up axis tilted more than this from vertical, rad.
        scene: the task's MJCF scene relative to the robot's folder (None: the flat
            ``scene.xml``); a terrain scene adds boxes to the floor (:mod:`assets.terrain`).
        goal_height: top of the ground under the goal, m: the goal state stands this much
            higher (a step's top for ``step_up``).
        waypoints: ((t_s, (x[, y])), ...): base positions the planner must pass within
            ``goal_tolerance`` of, at the node nearest t_s (``hop_around``).
        guess: planner only: a shaped initial guess after the landing (None: the base glides
            to the goal, :meth:`trajopt.problem.Problem.guess_state`); ``"biped_walk"``: the
            stepping guess of :mod:`trajopt.gait_guess` (a guess, not a contact schedule).
        end_at_rest: planner only, soft contact (the hard models keep a free end, see
            :meth:`trajopt.problem.Problem.for_task`): the last node is a static equilibrium (all
            accelerations zero, so the contact forces and controls hold the robot), not just a
            state of zero velocity. Without it a hopper's plan could end at the top of a bounce (v = 0,
            a = −g): the 3D hop's did, 9 cm above the height MuJoCo stands it at, and no
            tracker brought the hopper to rest (docs/results: ``mpc_quality``).
        mpc_horizon: the receding horizon the MPC's ``default`` preset uses for this task, s
            (validate.controllers.mpc, ``MPCSettings.task_horizon``; None: the preset's 0.3 s).
            Like mujoco_mpc's per-task planner settings: measured per task, not per robot
            (the planar hopper's 0.6 s of ``hop_forward`` drops it from the step of ``step_up``).
    """

    robot: str
    name: str
    q_start: tuple
    q_stand: tuple
    goal: tuple
    goal_dofs: tuple
    height_dof: int
    default_height: float
    foot_clearance_at_zero: float
    duration: float
    nodes: int
    q_weight: tuple
    v_weight: tuple
    terminal_scale: float = 50.0
    r_effort: float = 1e-3
    r_rate: float = 1e-3
    goal_range: tuple = (-2.0, 2.0)
    base_bounds: dict = field(default_factory=dict)
    goal_tolerance: float = 0.05
    tilt_dofs: tuple = (2,)
    min_torso_height: float = 0.25
    max_tilt: float = 1.0
    scene: str | None = None
    goal_height: float = 0.0
    waypoints: tuple = ()
    guess: str | None = None
    end_at_rest: bool = True
    mpc_horizon: float | None = None

    # ----------------------------------------------------------------- derived
    @property
    def nq(self) -> int:
        return len(self.q_start)

    def initial_state(self, height: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(q0, v0) for a start with the foot ``height`` m above the floor (default task height)."""
        h = self.default_height if height is None else float(height)
        if not np.isfinite(h) or h < 0.0 or h > 1.0:
            raise ValueError(f"initial height {height!r} m is outside the allowed range [0, 1] m")
        q0 = np.array(self.q_start, dtype=float)
        q0[self.height_dof] = h - self.foot_clearance_at_zero
        return q0, np.zeros(self.nq)

    def goal_state(self, goal=None) -> np.ndarray:
        """(nq + nv,) goal state: standing still at the goal base position."""
        g = self.check_goal(goal)
        q = np.array(self.q_stand, dtype=float)
        for dof, value in zip(self.goal_dofs, g):
            q[dof] = value
        q[self.height_dof] += self.goal_height
        return np.concatenate([q, np.zeros(self.nq)])

    def check_goal(self, goal=None) -> np.ndarray:
        """The goal as a (len(goal_dofs),) array; a clear ValueError if it is malformed."""
        g = np.array(self.goal if goal is None else goal, dtype=float).reshape(-1)
        if g.shape != (len(self.goal_dofs),):
            raise ValueError(
                f"goal for {self.robot}/{self.name} must have {len(self.goal_dofs)} value(s) "
                f"({', '.join(['x', 'y'][: len(self.goal_dofs)])}), got {g.size}")
        if not np.all(np.isfinite(g)):
            raise ValueError(f"goal must be finite numbers, got {g.tolist()}")
        lo, hi = self.goal_range
        if np.any(g < lo) or np.any(g > hi):
            raise ValueError(f"goal {g.tolist()} m is out of reach; allowed per axis: [{lo}, {hi}] m")
        return g

    def fallen(self, qpos) -> bool:
        """The fall rule, shared by the environments and the metrics: base height below
        ``min_torso_height`` or cos(tilt) = Π cos(tilt angles) below cos(``max_tilt``)."""
        if qpos[self.height_dof] < self.min_torso_height:
            return True
        c = 1.0
        for i in self.tilt_dofs:
            c *= math.cos(qpos[i])
        return c < self._cos_max_tilt

    @cached_property
    def _cos_max_tilt(self) -> float:
        return math.cos(self.max_tilt)

    def Q(self) -> np.ndarray:
        """(nq + nv,) diagonal of the running weight Q."""
        return np.concatenate([self.q_weight, self.v_weight]).astype(float)

    def H(self) -> np.ndarray:
        """(nq + nv,) diagonal of the terminal weight H."""
        return self.terminal_scale * self.Q()

    def running_cost(self, x: np.ndarray, goal=None) -> np.ndarray:
        """(x - x_goal)^T Q (x - x_goal) for x of shape (..., nq + nv)."""
        e = np.asarray(x, dtype=float) - self.goal_state(goal)
        return np.sum(self.Q() * e * e, axis=-1)


# Hopper: torso origin is the hip; foot sphere centre 0.5 + r below it, radius 0.02.
_HOPPER_LEG = 0.52
_PLANAR_HOPPER = Task(
    robot="planar_hopper", name="hop_forward",
    #        rootx rootz rooty hip  leg
    q_start=(0.0, 0.0, 0.0, 0.0, 0.0),
    q_stand=(0.0, _HOPPER_LEG - 0.002, 0.0, 0.0, 0.0),
    goal=(1.0,), goal_dofs=(0,), height_dof=1,
    default_height=0.25, foot_clearance_at_zero=-_HOPPER_LEG,
    duration=2.0, nodes=60,
    q_weight=(10.0, 10.0, 2.0, 0.2, 0.2),
    v_weight=(0.2, 0.2, 0.05, 0.01, 0.01),
    goal_range=(-2.0, 2.0),
    base_bounds={1: (0.3, 2.0), 2: (-1.0, 1.0)},
    # MPC (2-cm CoM) at rest, six variants from five starts (2026-12-18): 3.2 / 4.4 / 5.0 of 6
    # at 0.3 / 0.5 / 0.6 s (the note at validate.controllers.mpc.MPC_WEIGHTS)
    mpc_horizon=0.6,
)

_HOPPER3D = Task(
    robot="hopper3d", name="hop_diagonal",
    #        x    y    z    roll pitch yaw  hx   hy   hz   leg
    q_start=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    q_stand=(0.0, 0.0, _HOPPER_LEG - 0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    goal=(0.5, 0.5), goal_dofs=(0, 1), height_dof=2,
    default_height=0.25, foot_clearance_at_zero=-_HOPPER_LEG,
    # 80 nodes (25 ms), not 50 (41 ms). Measured (HS soft, 2026-12-18): at 50 nodes IPOPT took
    # 717 iterations to a poor optimum (cost 8.2) whose "rest" is the apex of a last small hop
    # (foot 4.4 cm up one node before t_f, base rising at 0.45 m/s), so MPC stood in 1-2 of 6
    # variants; at 64 / 80 / 100 nodes it took 251 / 249 / 332 iterations to cost 3.1 / 3.1 / 3.2,
    # and the 80-node plan stands still over its last nodes (MPC at rest in 5 of 6; 64: 1, 100: 4)
    duration=2.0, nodes=80,
    q_weight=(10.0, 10.0, 10.0, 2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 0.2),
    v_weight=(0.2, 0.2, 0.2, 0.05, 0.05, 0.05, 0.01, 0.01, 0.01, 0.01),
    goal_range=(-1.5, 1.5),
    base_bounds={2: (0.3, 2.0), 3: (-1.0, 1.0), 4: (-1.0, 1.0), 5: (-3.2, 3.2)},
    tilt_dofs=(3, 4),
)

# Biped: hips 0.1 m below the torso origin, thigh and shin 0.4 m, foot radius 0.02.
_BIPED_STRAIGHT = 0.1 + 0.8 + 0.02
_BIPED = Task(
    robot="biped", name="step_forward",
    #        rootx rootz rooty lhip lknee rhip rknee
    q_start=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    q_stand=(0.0, 0.88, 0.0, 0.2, 0.4, -0.2, 0.4),
    goal=(1.0,), goal_dofs=(0,), height_dof=1,
    default_height=0.1, foot_clearance_at_zero=-_BIPED_STRAIGHT,
    duration=2.0, nodes=50,
    q_weight=(10.0, 10.0, 5.0, 0.05, 0.05, 0.05, 0.05),
    v_weight=(0.2, 0.2, 0.1, 0.01, 0.01, 0.01, 0.01),
    goal_range=(-2.0, 2.0),
    base_bounds={1: (0.5, 2.0), 2: (-1.0, 1.0)},
    min_torso_height=0.5,
    # MPC (2-cm CoM) at rest, six variants from five starts (2026-12-18): 5.0 / 5.8 of 6 at
    # 0.3 / 0.5 s
    mpc_horizon=0.5,
)

#: limits that protect the machine from a request that would run for hours or fill the memory:
#: planner nodes, horizon (s), and the nodes and duration (s) of a plan file that is loaded
MAX_NODES = 600
DURATION_RANGE_S = (0.05, 10.0)
MAX_PLAN_NODES = 200_000
MAX_PLAN_DURATION_S = 60.0

# Harder than the report's: the planner must find the gait (no contact schedule is given).
#: planar hopper: 3 m in 4 s, ending at rest (measured: several flight phases)
_HOP_FAR = replace(_PLANAR_HOPPER, name="hop_far", goal=(3.0,), duration=4.0, nodes=120, goal_range=(-4.0, 4.0),
                  mpc_horizon=None)
#: biped: 3 m in 4 s, ending at rest, stepping. Two changes from the report's biped task, both
#: measured on the soft Hermite-Simpson plan (docs/results: ``walk_gait``): the running weight on
#: the base's distance to the goal is 0.1 instead of 10 — ∫ 10 (x − x_goal)² dt pays for
#: arriving early, and the plans lunged: base at 3 m by 1.3 s, then stood (stances R, R, R, L, L;
#: hard_noslip from the stepping guess L, R, R, R, R, L, L, R) — and the stepping guess of
#: :mod:`trajopt.gait_guess` (a guess, not a contact schedule).
_WALK = replace(_BIPED, name="walk", goal=(3.0,), duration=4.0, nodes=100, goal_range=(-4.0, 4.0),
                q_weight=(0.1,) + _BIPED.q_weight[1:], guess="biped_walk", mpc_horizon=None)
#: planar hopper: onto the 10-cm box whose near face is 0.6 m ahead (terrain/scene_step.xml),
#: ending at rest on top of it, 1.0 m ahead (the box spans x = 0.6 … 1.6 m). The goal range
#: keeps the goal on the box's top. MPC horizon: the preset's 0.3 s — with the 2-cm CoM at 0.6 s
#: the hard_noslip plan's replay under ``mujoco`` fell at 0.87-1.87 s from five of five starts
#: (at 0.5 s from the plan's start too), at 0.3 s it ends 4.9-5.2 mm from the goal from all five
#: (measured 2026-12-18). The other derived
#: tasks keep 0.3 s as well: the longer horizons were not measured on them.
_STEP_UP = replace(_PLANAR_HOPPER, name="step_up", goal=(1.0,), duration=2.0, nodes=60, goal_range=(0.7, 1.5),
                   scene="terrain/scene_step.xml", goal_height=0.1, mpc_horizon=None)

#: 3D hopper: out to (1, 0) by t = 1.5 s and back to (0, 0.5), ending at rest, in 3 s
_HOP_AROUND = replace(_HOPPER3D, name="hop_around", goal=(0.0, 0.5), duration=3.0, nodes=75,
                      waypoints=((1.5, (1.0, 0.0)),))

TASKS: dict[str, dict[str, Task]] = {
    "planar_hopper": {"hop_forward": _PLANAR_HOPPER, "hop_far": _HOP_FAR, "step_up": _STEP_UP},
    "hopper3d": {"hop_diagonal": _HOPPER3D, "hop_around": _HOP_AROUND},
    "biped": {"step_forward": _BIPED, "walk": _WALK},
}
assert set(TASKS) == set(ROBOTS)


def task_scene(robot: str, task: str | None) -> str | None:
    """The MJCF scene of ``robot``'s task ``task`` (None: the flat scene; also for an unknown
    task name, as in a plan file written before the task existed)."""
    spec = TASKS.get(robot, {}).get(task) if task is not None else None
    return None if spec is None else spec.scene


def get_task(robot: str, task: str | None = None) -> Task:
    """The task ``task`` of ``robot`` (its only/default task when ``task`` is None)."""
    if robot not in TASKS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {', '.join(TASKS)}")
    if task is None:
        return next(iter(TASKS[robot].values()))
    if task not in TASKS[robot]:
        raise ValueError(f"unknown task {task!r} for {robot}; allowed: {', '.join(TASKS[robot])}")
    return TASKS[robot][task]
