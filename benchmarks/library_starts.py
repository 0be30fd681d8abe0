"""What each way of starting a library solve buys, against the default library start in the same run.

    python -m benchmarks.library_starts [--cells planar_hopper:hard_coulomb ...] [--ways states ipopt ...]
                                        [--repeats 3] [--json F]

The library mode (``trajopt.library.solve_from_library``) restarts IPOPT from the nearest
plan's own primal-dual point. Per cell (robot:contact, Hermite-Simpson at the task's N) this
solves ``bench_planner.LIBRARY_GOALS`` from nothing into a plan library (the solvers built
once, ``solve(shared_build=True)``), then the default task from that library in each way below,
``repeats`` times each, in one process:

* ``primal-dual`` — the neighbour's NLP point and multipliers, a hard plan at its last ε
  (``warm_duals``); a hard restart holds as much of the neighbour's contact schedule as
  ``--contact-schedule`` says (default ``free``: none, the full restart the table was measured
  with; the library's own default is ``full``, ``bench_planner library``).
* ``states`` — the neighbour's states, controls and forces alone (no NLP arrays), a hard plan
  through ``LIBRARY_EPS_SCHEDULE``.
* ``ipopt <option>`` — the primal-dual start with IPOPT options over
  ``trajopt.solve.WARM_START_OPTIONS`` (``OPTION_VARIANTS``, ``solve(restart_options=...)``:
  a restart solver of its own, built before it is timed).
* ``goal steps 2`` — a continuation in the goal: the midpoint goal from the neighbour, then the
  task's goal from that plan, both primal-dual.
* ``eps 1e-4 plans`` (hard contacts) — a second library whose plans stop at ε = 1e-4; the task
  restarts at 1e-4 from the neighbour's point there, then goes on to the last ε (1e-6).
* ``elastic mode`` (hard contacts) — the library and the task solved with
  ``complementarity='penalty'`` (p ≤ s, ρ·Σs in the cost) instead of the ε homotopy.

``--ways`` picks the groups after the primal-dual start (default: all of ``WAYS``), ``--options``
the IPOPT variants. Times are
wall / CPU of the whole call (transcription, cache look-up, loading the plan, the
solve), the median of the repeats; iterations are the sum over the call's stages.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

#: IPOPT warm-start options measured against ``trajopt.solve.WARM_START_OPTIONS``
OPTION_VARIANTS = {
    "bound push 1e-6": {"ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_mult_bound_push": 1e-6},
    "mu_init 1e-4": {"ipopt.mu_init": 1e-4},
    "mu_init 1e-6": {"ipopt.mu_init": 1e-6},
    "mu_strategy adaptive": {"ipopt.mu_strategy": "adaptive"},
    "mu_strategy adaptive, bound push 1e-6": {"ipopt.mu_strategy": "adaptive", "ipopt.warm_start_bound_push": 1e-6,
                                              "ipopt.warm_start_mult_bound_push": 1e-6},
}
#: the groups of ways after the primal-dual start (``--ways``)
WAYS = ("states", "ipopt", "goal-steps", "eps-plans", "elastic")

DEFAULT_CELLS = ("planar_hopper:hard_coulomb", "hopper3d:soft", "biped:hard_noslip")


def _summary(runs) -> dict:
    """``bench_planner.summarize_runs`` with the first run's stages and IPOPT status."""
    from benchmarks.bench_planner import summarize_runs

    first = runs[0][0]
    return {**summarize_runs(runs), "stage_iterations": [s["iterations"] for s in first.stages],
            "cost": first.cost if np.isfinite(first.cost) else None, "status": first.status}


def bench_cell(robot: str, contact: str, repeats: int, ways=WAYS, options=tuple(OPTION_VARIANTS),
               contact_schedule: str = "free") -> list[dict]:
    from benchmarks.bench_planner import _timed, build_library
    from trajopt.library import LIBRARY_EPS_SCHEDULE, solve_from_library
    from trajopt.problem import Problem
    from trajopt.solve import SOLVER_CACHE, solve
    from trajopt.trajectory import Trajectory

    hard = Problem.for_task(robot, contact=contact).contact.hard
    restart_kw = {"max_wall_time": 600, "contact_schedule": contact_schedule}  # every library restart
    task = lambda **kw: Problem.for_task(robot, contact=contact, **kw)  # noqa: E731
    rows = []

    def record(way, runs, baseline=None, **extra):
        row = {"robot": robot, "contact": contact, "way": way, "repeats": len(runs), **_summary(runs), **extra}
        if baseline is not None:
            row["wall_ratio"] = row["wall_s"] / baseline["wall_s"]
        rows.append(row)
        print(json.dumps(row), flush=True)
        return row

    with tempfile.TemporaryDirectory(prefix=f"starts_{robot}_") as tmp:
        SOLVER_CACHE.clear()
        (Path(tmp) / "final").mkdir()
        library, built = build_library(robot, contact, Path(tmp) / "final", max_wall_time=900)
        entry = library.nearest(task(), "hermite_simpson")
        solve_from_library(task(), library, **restart_kw)  # builds the warm solver: not timed
        base = record("primal-dual", [_timed(lambda: solve_from_library(task(), library, **restart_kw))
                                      for _ in range(repeats)], library_tasks=built)

        def states_only():
            plan = Trajectory.load(entry.path)
            plan = dataclasses.replace(plan, nlp_x=None, nlp_lam_x=None, nlp_lam_g=None)
            return solve(task(), warm_start=plan, shared_build=True, max_wall_time=600,
                         **({"eps_schedule": LIBRARY_EPS_SCHEDULE} if hard else {}))
        if "states" in ways:
            record("states", [_timed(states_only) for _ in range(repeats)], base)

        for name in (options if "ipopt" in ways else ()):  # a restart solver of its own per variant
            extra = {"restart_options": OPTION_VARIANTS[name]}
            solve_from_library(task(), library, **restart_kw, **extra)  # its build: not timed
            record(f"ipopt {name}", [_timed(lambda: solve_from_library(task(), library, **restart_kw, **extra))
                                     for _ in range(repeats)], base)

        goal_from, goal_to = np.asarray(entry.goal, float), np.asarray(task().meta["goal"], float)

        def goal_steps(steps=2):
            """The steps' results as one: the last step's plan, every step's stages and iterations."""
            plan, stages = Trajectory.load(entry.path), []
            for k in range(1, steps + 1):
                goal = (goal_from + (goal_to - goal_from) * k / steps).tolist()
                result = solve(task(goal=goal), warm_start=plan, shared_build=True, warm_duals=True, **restart_kw)
                stages += result.stages
                if not result.success:
                    break
                plan = result.trajectory
            return dataclasses.replace(result, stages=stages, iterations=sum(s["iterations"] for s in stages))
        if "goal-steps" in ways:
            record("goal steps 2", [_timed(goal_steps) for _ in range(repeats)], base)

        if hard and "eps-plans" in ways:
            (Path(tmp) / "eps").mkdir()
            loose, built_loose = build_library(robot, contact, Path(tmp) / "eps", max_wall_time=900, eps_final=1e-4)
            record("eps 1e-4 plans", [_timed(lambda: solve_from_library(task(), loose, **restart_kw,
                                                                        eps_schedule=(1e-4,)))
                                      for _ in range(repeats)], base, library_tasks=built_loose)
        if hard and "elastic" in ways:
            (Path(tmp) / "penalty").mkdir()
            elastic, built_elastic = build_library(robot, contact, Path(tmp) / "penalty", max_wall_time=900,
                                                   complementarity="penalty")
            solve_from_library(task(), elastic, max_wall_time=600, complementarity="penalty")  # warm solver build
            record("elastic mode", [_timed(lambda: solve_from_library(task(), elastic, max_wall_time=600,
                                                                      complementarity="penalty"))
                                    for _ in range(repeats)], base, library_tasks=built_elastic)
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.library_starts")
    parser.add_argument("--cells", nargs="+", default=list(DEFAULT_CELLS), help="robot:contact pairs")
    parser.add_argument("--ways", nargs="+", default=list(WAYS), choices=WAYS, help="groups after the primal-dual start")
    parser.add_argument("--options", nargs="+", default=list(OPTION_VARIANTS), choices=list(OPTION_VARIANTS),
                        metavar="OPTION", help="ipopt group: which of OPTION_VARIANTS (default: all)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--contact-schedule", default="free", choices=["free", "stance", "full"],
                        help="what of the neighbour's contact schedule a hard primal-dual restart holds "
                             "(solve(contact_schedule=...)); 'free', the setting of the published table, is the "
                             "full restart (the library's default is 'full')")
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    import assets
    from benchmarks.bench_planner import finish, machine
    from trajopt.contact import CONTACT_MODELS

    cells = []
    for cell in args.cells:
        robot, _, contact = cell.partition(":")
        if robot not in assets.ROBOTS or contact not in CONTACT_MODELS:
            parser.error(f"cell {cell!r} is not robot:contact; robots: {', '.join(assets.ROBOTS)}; "
                         f"contacts: {', '.join(CONTACT_MODELS)}")
        cells.append((robot, contact))
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    out = {"machine": machine(), "starts": [row for robot, contact in cells for row in bench_cell(robot, contact, args.repeats, args.ways, args.options, args.contact_schedule)]}
    return finish(out, args.json)


if __name__ == "__main__":
    sys.exit(main())
