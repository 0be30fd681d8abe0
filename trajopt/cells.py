"""One planner cell as a function a Ray worker runs: the task's problem solved with one
contact model and scheme, the plan returned as bytes (the driver writes files)."""
from __future__ import annotations

import hashlib

from assets.engine import node_id


def solve_cell(inputs: dict, warm: dict | None = None) -> dict:
    """Solve one cell; ``warm`` is the soft cell's result (its plan warm-starts this one).

    ``inputs``: robot, contact, scheme, max_wall_time_s, and optionally nodes (default: the
    task's), goal and initial_height (default: the task's). Returns ``{"metrics", "plan_bytes"
    (None if it failed)}``."""
    from trajopt.problem import Problem
    from trajopt.solve import solve
    from trajopt.trajectory import Trajectory

    warm_plan = None
    if warm is not None and warm.get("plan_bytes"):
        warm_plan = Trajectory.from_bytes(warm["plan_bytes"])
    problem = Problem.for_task(inputs["robot"], inputs.get("task"), contact=inputs["contact"], nodes=inputs.get("nodes"),
                               goal=inputs.get("goal"), initial_height=inputs.get("initial_height"))
    result = solve(problem, scheme=inputs["scheme"], warm_start=warm_plan, max_wall_time=inputs["max_wall_time_s"])
    metrics = {**result.summary(), "solve_status": result.status, "node_id": node_id(),
               "stages": result.stages}
    traj = result.trajectory
    metrics["build_time_s"] = traj.meta.get("build_time_s") if traj is not None else None
    plan_bytes = traj.to_bytes() if result.success and traj is not None else None
    if plan_bytes is not None:
        metrics["plan_sha256"] = hashlib.sha256(plan_bytes).hexdigest()
    return {"metrics": metrics, "plan_bytes": plan_bytes}
