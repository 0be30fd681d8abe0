"""The trajectory-optimisation problem, defined apart from the transcription method.

In the manner of rockit: a ``Problem`` holds the robot, the contact model, the start
state, the goal, the horizon, the bounds and the cost weights; a scheme turns it into an
NLP (``trajopt.transcription``). The cost is the report's greedy goal cost (Results):

    J = (x_N − x_goal)ᵀ H (x_N − x_goal) + ∫ (x − x_goal)ᵀ Q (x − x_goal) dt
        + ∫ Σ_i R_i u_i² dt + Σ_k Σ_i R_rate,i (u_{k+1,i} − u_{k,i})² / ΔT_k

with diagonal Q, H (nx,), R, R_rate (nu,). The last two terms are the control-effort and
control-rate penalties the report recommends against bang-bang torques.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from assets.tasks import DURATION_RANGE_S, MAX_NODES, Task, get_task
from trajopt.contact import get_contact_model
from trajopt.contact.base import ContactModel, NoContact
from trajopt.model import RobotModel

#: margin (m) the planner lets a stop joint overshoot its range (the smooth stop pushes back)
STOP_MARGIN = 0.03
#: bound on every velocity component (m/s or rad/s): keeps the solver in a sane region
VELOCITY_BOUND = 50.0


@dataclass
class Problem:
    """A trajectory-optimisation problem. Shapes: x = (q, v) of size nx = 2 nv.

    Attributes:
        robot: the CasADi robot model.
        contact: the planning contact model instance.
        x0: (nx,) start state (fixed).
        x_goal: (nx,) goal state of the cost.
        duration: horizon t_f, s.
        nodes: number of nodes N (N − 1 intervals).
        Q, H: (nx,) running and terminal weights; R, R_rate: (nu,) effort and rate weights.
        variable_dt: make the interval lengths ΔT_k decision variables (report's y = {x, u, ΔT}).
        dt_range: (lo, hi) bounds of ΔT_k as multiples of duration / (N − 1).
        fixed_duration: with variable_dt, keep Σ ΔT_k = duration.
        x_lower, x_upper: (nx,) state bounds; u_lower, u_upper: (nu,) control bounds.
        meta: task description for the plan file (robot, task, goal).
        waypoints: ((t_s, {qpos index: value}, tolerance_m), ...): the base must pass within
            the tolerance of each value at the node nearest t_s (a hard constraint; a task's
            ``Task.waypoints``).
    """

    robot: RobotModel
    contact: ContactModel
    x0: np.ndarray
    x_goal: np.ndarray
    duration: float
    nodes: int
    Q: np.ndarray
    H: np.ndarray
    R: np.ndarray
    R_rate: np.ndarray
    variable_dt: bool = False
    dt_range: tuple = (0.5, 2.0)
    fixed_duration: bool = True
    x_lower: np.ndarray | None = None
    x_upper: np.ndarray | None = None
    u_lower: np.ndarray | None = None
    u_upper: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    waypoints: tuple = ()
    #: the last node is a static equilibrium: its accelerations are bounded to zero (the
    #: dynamics residual holds there too, so contact forces and controls carry the robot)
    end_at_rest: bool = False

    def __post_init__(self):
        r = self.robot
        nx = r.nx
        if not (isinstance(self.nodes, (int, np.integer)) and self.nodes >= 2):
            raise ValueError(f"nodes must be an integer ≥ 2, got {self.nodes!r}")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be a positive number of seconds, got {self.duration!r}")
        for name, size in (("x0", nx), ("x_goal", nx), ("Q", nx), ("H", nx), ("R", r.nu), ("R_rate", r.nu)):
            arr = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if arr.shape != (size,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be {size} finite numbers, got shape {arr.shape}")
            setattr(self, name, arr)
        if self.x_lower is None or self.x_upper is None:
            lo, hi = default_state_bounds(r)
            self.x_lower = lo if self.x_lower is None else self.x_lower
            self.x_upper = hi if self.x_upper is None else self.x_upper
        if self.u_lower is None:
            self.u_lower = r.ctrl_lower.copy()
        if self.u_upper is None:
            self.u_upper = r.ctrl_upper.copy()
        if np.any(self.x0 < self.x_lower - 1e-9) or np.any(self.x0 > self.x_upper + 1e-9):
            bad = np.flatnonzero((self.x0 < self.x_lower - 1e-9) | (self.x0 > self.x_upper + 1e-9))
            raise ValueError(f"start state is outside the state bounds at index {bad.tolist()}")

    @property
    def h_nominal(self) -> float:
        return self.duration / (self.nodes - 1)

    def guess_state(self, t: float) -> np.ndarray:
        """(nx,) initial-guess state at time t (s).

        Without a task: linear from x0 to x_goal. For a task that starts in the air
        (``meta['height_dof']``), a physically shaped guess: the base falls ballistically
        until the feet reach the ground, stays put horizontally in the air (no horizontal
        force in flight), then moves to the goal along a smoothstep over the first 60 % of
        the remaining time, at standing height. Measured on the planar hop: fewer
        iterations than the linear guess, which asks for horizontal motion in flight.
        """
        nv = self.robot.nv
        s = t / self.duration
        x = (1 - s) * self.x0 + s * self.x_goal
        x[nv:] = (self.x_goal[:nv] - self.x0[:nv]) / self.duration
        hdof, gdofs = self.meta.get("height_dof"), self.meta.get("goal_dofs")
        if hdof is None or not gdofs:
            return x
        g = float(np.linalg.norm(self.robot.mj.opt.gravity)) or 9.81
        # on terrain (assets.terrain) the standing height follows the ground under the base:
        # z_stand(x) = goal z − ground(goal) + ground(x); 0 on the flat floor (same numbers)
        terrain = getattr(self.robot, "terrain", None)

        def ground(xb):  # with a 0.1-m margin: the guessed foot clears an edge before it
            if terrain is None or terrain.flat:
                return 0.0
            return terrain.height(xb[0], xb[1] if len(xb) > 1 else 0.0, margin=0.1)

        axes = [self.x_goal[d] for d in gdofs]
        z_flat = self.x_goal[hdof] - ground(axes)
        drop = max(self.x0[hdof] - (z_flat + ground([self.x0[d] for d in gdofs])), 0.0)
        t_land = min(np.sqrt(2 * drop / g), 0.5 * self.duration)
        if self.meta.get("guess") == "biped_walk" and t > t_land:
            from trajopt.gait_guess import BipedWalkGuess

            walk = getattr(self, "_walk_guess", None)
            if walk is None or walk.t0 != t_land:
                walk = self._walk_guess = BipedWalkGuess(self, t_land)
            return walk.state(t)
        if t <= t_land:
            x[: nv] = self.x0[: nv]
            x[hdof] = self.x0[hdof] - 0.5 * g * t**2
            x[nv:] = 0.0
            x[nv + hdof] = -g * t
            return x
        # keyframes of the goal dofs: the start, each waypoint at its time, the goal at 60 % of
        # the time left after the last of them; a smoothstep between consecutive keyframes
        keys = [(t_land, {d: self.x0[d] for d in gdofs})]
        for tw, values, _ in sorted(self.waypoints, key=lambda w: w[0]):
            if tw > keys[-1][0]:
                keys.append((tw, {d: values.get(d, self.x_goal[d]) for d in gdofs}))
        t_last = keys[-1][0]
        keys.append((t_last + 0.6 * (self.duration - t_last), {d: self.x_goal[d] for d in gdofs}))
        i = next((j for j in range(len(keys) - 1) if t < keys[j + 1][0]), len(keys) - 2)
        (ta, xa), (tb, xb) = keys[i], keys[i + 1]
        span = tb - ta
        sig = min((t - ta) / span, 1.0)
        smooth, dsmooth = 3 * sig**2 - 2 * sig**3, (6 * sig - 6 * sig**2) / span
        x[: nv] = self.x_goal[: nv]
        x[nv:] = 0.0
        for d in gdofs:
            x[d] = xa[d] + smooth * (xb[d] - xa[d])
            x[nv + d] = dsmooth * (xb[d] - xa[d])
        if terrain is not None and not terrain.flat:
            x[hdof] = z_flat + ground([x[d] for d in gdofs])
        return x

    # ------------------------------------------------------------------ factory
    @classmethod
    def for_task(cls, robot: str | RobotModel, task: str | None = None, contact: str = "soft",
                 goal=None, duration: float | None = None, nodes: int | None = None,
                 initial_height: float | None = None, variable_dt: bool = False,
                 r_rate: float | None = None, end_at_rest: bool | None = None) -> "Problem":
        """The report's task for ``robot`` (the names of docs/ARCHITECTURE.md), weights from
        ``assets.tasks``; ``end_at_rest`` None: the task's (``Task.end_at_rest``) for the soft
        contact model, off for the hard ones (their plans, the study's hard cells, were measured
        with a free end). Measured on the planar hop (Hermite-Simpson): the rest stage of a hard
        plan, as ``solve``'s warm stage, costs +59 iterations (noslip) and +633 (Coulomb: 30 s
        instead of 13.5 s of CPU) and leaves the first-flight CoM drift at 0.49 / 0.63 mm; as
        the earlier cold restart it cost 440-500 and moved the drift to 0.9 / 2.8 mm."""
        if isinstance(robot, RobotModel):
            model = robot
            spec: Task = get_task(model.robot, task)
            if getattr(model, "scene", None) != spec.scene:
                raise ValueError(f"task {spec.name} needs the robot model of scene {spec.scene!r}, "
                                 f"got {getattr(model, 'scene', None)!r}")
        else:
            spec = get_task(robot, task)
            model = RobotModel(robot, scene=spec.scene)
        goal_arr = spec.check_goal(goal)
        if end_at_rest is None:
            end_at_rest = spec.end_at_rest and contact == "soft"
        q0, v0 = spec.initial_state(initial_height)
        duration = spec.duration if duration is None else float(duration)
        nodes = spec.nodes if nodes is None else nodes
        check_horizon(duration, nodes)
        scale = _control_scale(model)
        x_lo, x_hi = default_state_bounds(model)
        for dof, (lo, hi) in spec.base_bounds.items():
            x_lo[dof], x_hi[dof] = lo, hi
        return cls(
            robot=model,
            contact=get_contact_model(contact, model) if model.nc else NoContact(model),
            x0=np.concatenate([q0, v0]),
            x_goal=spec.goal_state(goal_arr),
            duration=duration,
            nodes=int(nodes),
            Q=spec.Q(), H=spec.H(),
            R=spec.r_effort / scale**2,
            R_rate=(spec.r_rate if r_rate is None else r_rate) / scale**2,
            variable_dt=variable_dt,
            x_lower=x_lo, x_upper=x_hi,
            waypoints=tuple((float(tw), dict(zip(spec.goal_dofs, map(float, xy))), spec.goal_tolerance)
                            for tw, xy in spec.waypoints),
            end_at_rest=bool(end_at_rest),
            meta={"robot": model.robot, "task": spec.name, "goal": goal_arr.tolist(),
                  "goal_dofs": list(spec.goal_dofs), "height_dof": spec.height_dof, "initial_height": spec.default_height
                  if initial_height is None else float(initial_height), "goal_tolerance_m": spec.goal_tolerance,
                  "end_at_rest": bool(end_at_rest), **({"guess": spec.guess} if spec.guess else {})},
        )


def check_horizon(duration: float, nodes: int) -> None:
    """ValueError unless ``duration`` (s) and ``nodes`` are within the limits of ``assets.tasks``."""
    lo, hi = DURATION_RANGE_S
    if not (np.isfinite(duration) and lo <= duration <= hi):
        raise ValueError(f"duration {duration!r} s is outside the allowed range [{lo}, {hi}] s")
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or not 2 <= nodes <= MAX_NODES:
        raise ValueError(f"nodes {nodes!r} is outside the allowed range [2, {MAX_NODES}] (an integer)")


def _control_scale(robot: RobotModel) -> np.ndarray:
    """(nu,) half-width of each control range (1 where unlimited): normalises effort."""
    half = (robot.ctrl_upper - robot.ctrl_lower) / 2
    return np.where(np.isfinite(half) & (half > 0), half, 1.0)


def default_state_bounds(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(nx,) bounds: joint ranges (stop joints get STOP_MARGIN beyond theirs), |v| ≤ VELOCITY_BOUND."""
    q_lo, q_hi = robot.joint_lower.copy(), robot.joint_upper.copy()
    for stop in robot.stops:
        q_lo[stop.dof] = stop.lower - STOP_MARGIN
        q_hi[stop.dof] = stop.upper + STOP_MARGIN
    v_b = np.full(robot.nv, VELOCITY_BOUND)
    return np.concatenate([q_lo, -v_b]), np.concatenate([q_hi, v_b])
