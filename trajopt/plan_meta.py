"""The ``meta`` of a Trajectory file: every key named once, with its type and meaning.

A plan's meta is written by ``Problem.for_task`` (the task), ``trajopt.solve`` (the solve) and,
for a simulated trajectory, ``validate.sim.Recorder`` plus the rollout that made it. It stays a
plain ``dict`` in memory (JSON in the file), typed by :class:`PlanMeta` and checked by
:func:`check_meta`: a key that is not listed here, or a value of the wrong type, is a
TrajectoryError naming the key — so a misspelt key fails where it is written, and a damaged
file fails where it is read, with a message instead of a KeyError somewhere downstream.
"""
from __future__ import annotations

from numbers import Integral, Real
from typing import TypedDict


class TrajectoryError(ValueError):
    """A trajectory file or array set is malformed; the message says what and why."""


_INT = (Integral,)
_NUM = (Real,)
_OPT_NUM = (Real, type(None))
_OPT_STR = (str, type(None))


class PlanMeta(TypedDict, total=False):
    """All keys are optional for the type; ``Trajectory.load`` requires ``robot`` and ``scheme``."""

    # the task (Problem.for_task)
    robot: str                  # planar_hopper | hopper3d | biped
    task: str                   # task name of assets.tasks
    goal: list                  # goal of the base, m: [x] or [x, y]
    goal_dofs: list             # qpos indices the goal sets
    height_dof: int             # qpos index of the base height
    initial_height: float       # foot clearance at t = 0, m
    goal_tolerance_m: float     # the plan reached the goal within this distance, m
    x_goal: list                # (nq + nv,) goal state of the cost
    guess: str                  # the task's shaped initial guess (assets.tasks.Task.guess), if any
    end_at_rest: bool           # the last node is a static equilibrium (zero accelerations)
    # the solve (trajopt.solve)
    contact: str                # planning contact model, or "sim:<variant>" for a recording
    scheme: str                 # transcription scheme, or "recorded" (linear interpolation)
    solver: str
    transcription: str          # a plan made by another tool (e.g. Drake's DirectCollocation)
    status: str                 # the solver's own return status
    success: bool               # converged and within goal_tolerance_m
    converged: bool             # the solver converged
    failure: str                # why success is False (None when it is True)
    iterations: int
    solve_time_s: float         # wall clock, s
    solve_cpu_s: float          # this process's CPU time, s
    build_time_s: float         # transcription and solver set-up, s
    build_reused: bool          # solve(shared_build=True) took its IPOPT solvers from the process's cache
    warm_duals: bool            # IPOPT restarted from the warm plan's own primal-dual NLP point (solve(warm_duals=True))
    contact_schedule: str       # a primal-dual restart of a hard plan: the warm plan's schedule it was solved on, "stance", "full" or "free" (solve(contact_schedule=...)); None otherwise
    warm_start_from: dict       # the library plan it started from {file, goal, initial_height} (trajopt.library)
    cost: float
    nodes: int
    duration: float             # horizon, s
    variable_dt: bool
    complementarity: str        # relaxed | penalty (hard contacts)
    eps_final: float            # last complementarity relaxation (hard contacts)
    contact_ties: str           # stance | midpoints | free: where a hard contact force may act (Hermite-Simpson)
    soft_contact_params: dict   # soft contact constants of the final solve stage {f0, kappa, upsilon_hat, dissipation}
    soft_stages: list           # stiffness continuation stages [{f0, kappa, status, iterations}]
    soft_start: dict            # hard contacts started from a soft solve {status, iterations, solve_time_s, used}
    max_penetration_m: float    # soft contact: the bound on the feet's depth the plan was solved with (None: none)
    max_defect: float
    max_dynamics_residual: float  # N
    max_complementarity: float
    goal_error_m: float
    mjcf_file: str              # <robot>/<file>.xml
    mjcf_sha256: str            # of the robot's MJCF files when planned
    joint_names: list
    actuator_names: list
    contact_sites: list
    environment: dict           # assets.provenance.environment()
    # a simulated trajectory (validate.sim.Recorder and the rollouts)
    sim_contact: str            # simulator contact variant
    dt: float                   # simulator step, s
    mujoco_warnings: int
    controller: str
    controller_info: dict
    plan_contact: str           # the replayed plan's contact model
    plan_scheme: str
    stopped: bool
    stop_reason: str            # nan | mujoco_warning | fallen | base_error
    stop_time_s: float
    fell_at_s: float
    horizon_s: float
    env_return: float
    seed: int


#: key → accepted Python types (JSON null where the writer may leave a value unset)
KEY_TYPES: dict[str, tuple] = {
    "robot": (str,), "task": (str,), "goal": (list,), "goal_dofs": (list,), "height_dof": _INT,
    "initial_height": _NUM, "goal_tolerance_m": _OPT_NUM, "x_goal": (list,), "guess": _OPT_STR, "end_at_rest": (bool,),
    "contact": (str,), "scheme": (str,), "solver": (str,), "transcription": (str,), "status": (str,), "success": (bool,),
    "converged": (bool,), "failure": _OPT_STR, "iterations": _INT, "solve_time_s": _NUM,
    "solve_cpu_s": _NUM, "build_time_s": _NUM, "build_reused": (bool,), "warm_duals": (bool,),
    "contact_schedule": (str, type(None)),
    "warm_start_from": (dict, type(None)), "cost": _NUM, "nodes": _INT, "duration": _NUM,
    "variable_dt": (bool,), "complementarity": _OPT_STR, "eps_final": _OPT_NUM,
    "contact_ties": _OPT_STR, "soft_contact_params": (dict, type(None)), "soft_stages": (list, type(None)),
    "soft_start": (dict, type(None)), "max_penetration_m": _OPT_NUM,
    "max_defect": _NUM,
    "max_dynamics_residual": _NUM, "max_complementarity": _NUM, "goal_error_m": _NUM,
    "mjcf_file": (str,), "mjcf_sha256": _OPT_STR, "joint_names": (list,), "actuator_names": (list,),
    "contact_sites": (list,), "environment": (dict,),
    "sim_contact": (str,), "dt": _NUM, "mujoco_warnings": _INT, "controller": (str,),
    "controller_info": (dict,), "plan_contact": _OPT_STR, "plan_scheme": _OPT_STR, "stopped": (bool,),
    "stop_reason": _OPT_STR, "stop_time_s": _OPT_NUM, "fell_at_s": _OPT_NUM, "horizon_s": _OPT_NUM,
    "env_return": _OPT_NUM, "seed": _INT,
}
assert set(KEY_TYPES) == set(PlanMeta.__annotations__)


def check_meta(meta) -> None:
    """Raise TrajectoryError unless ``meta`` is a dict of known keys with values of their types."""
    if not isinstance(meta, dict):
        raise TrajectoryError(f"meta must be a JSON object (a dict), got {type(meta).__name__}")
    for key, value in meta.items():
        types = KEY_TYPES.get(key)
        if types is None:
            raise TrajectoryError(f"meta key {key!r} is unknown; the keys are those of trajopt.plan_meta.PlanMeta")
        ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
        if not ok:
            names = {type(None): "null", Integral: "an integer", Real: "a number"}
            allowed = " or ".join(names.get(t, t.__name__) for t in types)
            raise TrajectoryError(f"meta {key!r} must be {allowed}, got {type(value).__name__}")
