"""Realistic soft ground: the default soft plans against plans that may sink at most 1 cm.

    python -m benchmarks.soft_ground [--robots R ...] [--depth 0.005] [--json FILE]

For each robot's default task (soft contact, Hermite-Simpson, the task's N) two plans:

* ``default`` — the report's soft model with the MJCF's constants (f0 = 50 N, κ = 1e4 N/m),
  feet free to sink (the "swamp" of issue 16: 3–10 cm);
* ``bounded`` — ``solve(max_penetration=DEPTH, stiffness_schedule=STIFFNESS_SCHEDULE)``: the
  stiffness continuation to f0 = 5 N, κ = 3.16e5 N/m with the feet's depth bounded at every
  node, midpoint and quarter-interval sample of the plan's interpolant, tightening stage by
  stage to ``DEPTH`` at the last (``trajopt.solve.solve``'s ``max_penetration``).

Per plan: solve wall and CPU time, iterations, cost, the audit's deepest penetration on the
plan's own interpolant, and the sim-to-plan mismatch under MuJoCo's default contact
(``mujoco``): the one-interval defect (``validate.replay.interval_defects``), the open-loop
replay's time to divergence, and the MPC replay's final goal error and success.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

#: plan points may sink at most this deep (m); the interpolant between them dipped under 1 mm
#: more (5.0–5.6 mm deep, measured 2026-12-18)
DEFAULT_DEPTH_M = 0.005


def measure(robot: str, depth: float | None) -> dict:
    from trajopt.audit import audit
    from trajopt.problem import Problem
    from trajopt.solve import STIFFNESS_SCHEDULE, solve
    from validate.replay import interval_defects, replay

    kwargs = {} if depth is None else {"max_penetration": depth, "stiffness_schedule": STIFFNESS_SCHEDULE}
    t0, c0 = time.perf_counter(), time.process_time()
    result = solve(Problem.for_task(robot), **kwargs)
    row = {"robot": robot, "plan": "default" if depth is None else f"bounded {1000 * depth:g} mm",
           "solved": result.success, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
           "iterations": result.iterations, "cost": result.cost}
    plan = result.trajectory
    if plan is None:
        return row
    verdict = audit(plan)
    row["max_penetration_m"] = verdict["max_penetration_m"]
    row["audit_failed"] = verdict["failed_checks"]
    row.update(interval_defects(plan, "mujoco"))
    open_loop = replay(plan, "open_loop", "mujoco").metrics
    row["open_loop_divergence_s"] = open_loop["time_to_divergence_s"]
    mpc = replay(plan, "mpc", "mujoco").metrics
    row["mpc_final_error_m"] = mpc["final_goal_error_m"]
    row["mpc_success"] = mpc["success"]
    return row


def main(argv=None) -> int:
    import assets

    parser = argparse.ArgumentParser(prog="python -m benchmarks.soft_ground", description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=list(assets.ROBOTS), choices=list(assets.ROBOTS))
    parser.add_argument("--depth", type=float, default=DEFAULT_DEPTH_M, help="max penetration of the bounded plans, m")
    parser.add_argument("--json", default=None, help="also write the rows to this JSON file")
    args = parser.parse_args(argv)
    if not 0 <= args.depth <= 0.1:
        print(f"error: --depth must be in [0, 0.1] m, got {args.depth}", file=sys.stderr)
        return 2
    rows = []
    for robot in args.robots:
        for depth in (None, args.depth):
            row = measure(robot, depth)
            rows.append(row)
            print(json.dumps(row, default=float), flush=True)
    out = {"machine": {"cpus": os.cpu_count(), "load_avg_1min_end": os.getloadavg()[0]}, "rows": rows}
    if args.json:
        from pathlib import Path

        from assets.outputs import write_text
        write_text(Path(args.json), json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
