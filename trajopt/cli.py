"""Command line of the planner (docs/ARCHITECTURE.md, "Command line").

    python -m trajopt list [--json]
    python -m trajopt audit PLAN.npz [--json]
    python -m trajopt reproduce [--out results/] [--robots ...] [--contacts ...] [--schemes ...]
        [--workers N] [--address auto|ray://HOST:PORT]
    python -m trajopt solve --robot planar_hopper [--task hop_forward] [--contact soft]
        [--scheme hermite_simpson] [--solver ipopt] [--nodes N] [--goal-x X] [--goal-y Y]
        [--duration T] [--initial-height H] [--variable-dt] [--warm-start PLAN | --library DIR [--contact-schedule S]] [--stiffen]
        [--max-penetration D] [--free-end]
        [--out plans/plan.npz] [--plot F.png] [--json]

``solve`` audits the plan it found (``trajopt.audit``: the interpolant between the nodes, finely
sampled) and reports it as ``audit`` and ``audit_passed`` in ``--json``, with a warning line on
stderr when a check fails. ``success`` keeps its meaning — converged and within the goal
tolerance — so a plan that fails the audit is still written and still exits 0: the audit is a
statement about the plan's physics between its points, not about the solve, and a caller that
needs it checks ``audit_passed``. ``audit`` exits 0 whether the plan passes or not (the verdict
is the result: ``passed``), 2 on a missing or malformed plan file.

Exit codes: 0 solved (plan written), 1 failed — the solver did not converge, or it converged
to a plan that ends outside the task's goal tolerance (``failure`` says which; no plan is
written either way), 2 bad input (one line, nothing written), 130 interrupted (nothing
written). With ``--json`` the last line of stdout is one JSON object and the solver is quiet.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import assets
from assets.provenance import environment
from assets.tasks import TASKS

from assets.tasks import DURATION_RANGE_S, MAX_NODES
from assets.cli import EXIT_FAILED, EXIT_OK, UsageError, integer_in, kept, number_in, output_file, output_folder
from assets.cli import Parser as _Parser
from assets.cli import finite as _finite
from assets.cli import positive as _positive
from assets.cli import run as _run


def build_parser() -> argparse.ArgumentParser:
    from trajopt.contact import CONTACT_MODELS
    from trajopt.schemes import SCHEMES
    from trajopt.solve import SOLVERS

    parser = _Parser(prog="python -m trajopt", description="Trajectory optimisation through contact.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    ls = sub.add_parser("list", help="robots, tasks, contact models, schemes, solvers")
    ls.add_argument("--json", action="store_true")

    s = sub.add_parser("solve", help="plan one task")
    s.add_argument("--robot", required=True, choices=assets.ROBOTS)
    s.add_argument("--task", default=None)
    s.add_argument("--contact", default="soft", choices=list(CONTACT_MODELS))
    s.add_argument("--scheme", default="hermite_simpson", choices=list(SCHEMES))
    s.add_argument("--solver", default="ipopt", choices=list(SOLVERS))
    s.add_argument("--nodes", type=integer_in(2, MAX_NODES), default=None,
                   help=f"number of nodes N, 2..{MAX_NODES} (default: the task's)")
    s.add_argument("--goal-x", type=_finite, default=None, help="goal of the base in x, m")
    s.add_argument("--goal-y", type=_finite, default=None, help="goal of the base in y, m (hopper3d)")
    s.add_argument("--duration", type=number_in(*DURATION_RANGE_S, " s"), default=None,
                   help=f"horizon, {DURATION_RANGE_S[0]:g}..{DURATION_RANGE_S[1]:g} s")
    s.add_argument("--initial-height", type=_finite, default=None, help="foot clearance at t=0, m")
    s.add_argument("--variable-dt", action="store_true", help="interval lengths as decision variables")
    s.add_argument("--complementarity", default="relaxed", choices=["relaxed", "penalty"])
    s.add_argument("--warm-start", default=None, help="a plan (.npz) to start from")
    s.add_argument("--library", default=None, metavar="DIR",
                   help="a folder of plans: start from the one of the same robot, task and contact model (else its "
                        "soft plan) whose goal and start height are nearest (trajopt.library)")
    s.add_argument("--contact-schedule", default=None, choices=["stance", "full", "free"],
                   help="--library, hard contacts: hold the library plan's stance and flight and its sticking and sliding "
                        "(default 'full'), its stance and flight only ('stance'), or restart the full complementarity "
                        "NLP ('free')")
    s.add_argument("--stiffen", action="store_true",
                   help="soft contact: stiffness continuation to f0 = 5 N, kappa = 3.16e5 N/m (trajopt.solve.STIFFNESS_SCHEDULE)")
    s.add_argument("--max-penetration", type=number_in(0.0, 0.1, " m"), default=None, metavar="D",
                   help="soft contact: the feet sink at most D m at every plan point and quarter-interval sample")
    s.add_argument("--free-end", action="store_true",
                   help="soft contact: the last node need not be a static equilibrium (the task ends at rest by default)")
    s.add_argument("--max-iter", type=integer_in(1, 100_000), default=3000)
    s.add_argument("--out", default=None, help="plan file to write (.npz); default plans/<robot>_<contact>_<scheme>.npz")
    s.add_argument("--plot", default=None, help="write report-style figures to this PNG")
    s.add_argument("--json", action="store_true", help="quiet; one JSON object on the last line of stdout")

    au = sub.add_parser("audit", help="check a plan between its nodes (penetration, off-ground force, flight momentum)")
    au.add_argument("plan", help="a plan file (.npz)")
    au.add_argument("--json", action="store_true", help="one JSON object on the last line of stdout")

    rp = sub.add_parser("reproduce", help="the report's grid: robot x contact model x scheme")
    rp.add_argument("--out", default="results", help="folder for the table, CSV, plans and figures")
    rp.add_argument("--robots", nargs="+", default=list(assets.ROBOTS), choices=assets.ROBOTS)
    rp.add_argument("--contacts", nargs="+", default=list(CONTACT_MODELS), choices=list(CONTACT_MODELS))
    rp.add_argument("--schemes", nargs="+", default=list(SCHEMES), choices=list(SCHEMES))
    rp.add_argument("--max-wall-time", type=_positive, default=300.0, help="per solve stage, s")
    rp.add_argument("--no-plots", action="store_true")
    rp.add_argument("--workers", type=integer_in(1, 1024), default=None,
                    help="CPUs of the local Ray (default: the machine's cores)")
    rp.add_argument("--address", default=None, help="join a Ray cluster: auto or ray://HOST:PORT")
    rp.add_argument("--json", action="store_true")
    return parser


def cmd_list(args) -> int:
    from trajopt.contact import CONTACT_MODELS
    from trajopt.schemes import SCHEMES
    from trajopt.solve import SOLVERS

    info = {"robots": list(assets.ROBOTS), "tasks": {r: list(t) for r, t in TASKS.items()},
            "contact_models": list(CONTACT_MODELS), "schemes": list(SCHEMES), "solvers": list(SOLVERS)}
    if args.json:
        print(json.dumps(info))
    else:
        for key, value in info.items():
            print(f"{key}: {value}")
    return EXIT_OK


def _goal_from_args(args, task) -> list | None:
    if args.goal_x is None and args.goal_y is None:
        return None
    goal = list(task.goal)
    if args.goal_x is not None:
        goal[0] = args.goal_x
    if args.goal_y is not None:
        if len(goal) < 2:
            raise UsageError(f"--goal-y is only for robots that move in y (hopper3d); {args.robot} is planar")
        goal[1] = args.goal_y
    return goal


def cmd_solve(args) -> int:
    from assets.tasks import get_task
    from trajopt.problem import Problem
    from trajopt.schemes import get_scheme
    from trajopt.solve import STIFFNESS_SCHEDULE, solve
    from trajopt.trajectory import Trajectory

    if args.stiffen and args.contact != "soft":  # usage checks first: nothing built or printed yet
        raise UsageError(f"--stiffen is for the soft contact model, not {args.contact}")
    if args.max_penetration is not None and args.contact != "soft":
        raise UsageError(f"--max-penetration is for the soft contact model, not {args.contact}")
    task = get_task(args.robot, args.task)
    goal = _goal_from_args(args, task)
    out = output_file("--out", ".npz")(args.out or Path("plans") / f"{args.robot}_{args.contact}_{args.scheme}.npz")
    plot = output_file("--plot", ".png")(args.plot) if args.plot else None
    warm = library = None
    if args.warm_start and args.library:
        raise UsageError("--warm-start and --library both choose the start; give one of them")
    if args.contact_schedule is not None and not args.library:
        raise UsageError("--contact-schedule applies to a start from --library; give --library DIR")
    if args.library:
        from trajopt.library import PlanLibrary
        try:
            library = PlanLibrary(args.library)
        except ValueError as exc:
            raise UsageError(f"--library: {exc}") from None
    if args.warm_start:
        warm = Trajectory.load(args.warm_start)
        if warm.meta.get("robot") != args.robot:
            raise UsageError(f"--warm-start plan is for robot {warm.meta.get('robot')!r}, not {args.robot!r}")
    nodes = args.nodes if args.nodes is not None else task.nodes * get_scheme(args.scheme).default_node_factor
    problem = Problem.for_task(args.robot, task.name, contact=args.contact, goal=goal, duration=args.duration,
                               nodes=nodes, initial_height=args.initial_height, variable_dt=args.variable_dt,
                               end_at_rest=False if args.free_end else None)
    verbose = not args.json
    if verbose:
        print(f"solving {args.robot}/{task.name}: contact={args.contact} scheme={args.scheme} "
              f"solver={args.solver} N={nodes} T={problem.duration:g}s goal={problem.meta['goal']}", flush=True)
    options = dict(scheme=args.scheme, solver=args.solver, verbose=verbose, complementarity=args.complementarity,
                   max_iter=args.max_iter, stiffness_schedule=STIFFNESS_SCHEDULE if args.stiffen else None,
                   max_penetration=args.max_penetration)
    if library is not None:
        from trajopt.library import solve_from_library
        if args.contact_schedule is not None:
            options["contact_schedule"] = args.contact_schedule
        result = solve_from_library(problem, library, shared_build=False, **options)
        start = result.trajectory.meta.get("warm_start_from") if result.trajectory is not None else None
        if verbose:
            held = result.trajectory.meta.get("contact_schedule") if result.trajectory is not None else None
            print(f"  started from {start['file'] if start else 'nothing (no plan of this task in the library)'}"
                  + (f"; contact schedule: {held}" if held else ""), flush=True)
    else:
        result = solve(problem, warm_start=warm, **options)
    written = None
    audit_result = None
    if result.trajectory is not None and result.converged:
        from trajopt.audit import audit, summary_line
        audit_result = audit(result.trajectory, robot=problem.robot)
        if not audit_result["passed"]:
            print(f"warning: the plan {'is written but ' if result.success else ''}fails its audit: "
                  f"{summary_line(audit_result)}", file=sys.stderr)
    if result.success and result.trajectory is not None:
        if plot is not None:
            from trajopt.plots import plot_plan
            kept(plot_plan(result.trajectory, plot))
        written = kept(result.trajectory.save(out))
    summary = {"robot": args.robot, "task": task.name, "contact": args.contact, "scheme": args.scheme,
               "solver": args.solver, "nodes": nodes, "status": result.status, "success": result.success,
               "converged": result.converged, "failure": result.failure,
               "iterations": result.iterations, "solve_time_s": round(result.solve_time_s, 4),
               "cost": result.cost, "goal_error_m": result.goal_error_m, "max_defect": result.max_defect,
               "max_complementarity": result.max_complementarity, "plan": written,
               "warm_start_from": (result.trajectory.meta.get("warm_start_from")
                                   if result.trajectory is not None else None),
               "contact_schedule": (result.trajectory.meta.get("contact_schedule")
                                    if result.trajectory is not None else None),
               "audit_passed": None if audit_result is None else audit_result["passed"], "audit": audit_result,
               "environment": environment()}
    if args.json:
        print(json.dumps(summary))
    else:
        verdict = "solved" if result.success else "FAILED"
        print(f"{verdict}: {result.status} in {result.iterations} iterations, {result.solve_time_s:.2f} s; "
              f"cost {result.cost:.4g}, goal error {result.goal_error_m * 100:.2f} cm, "
              f"max defect {result.max_defect:.1e}, max complementarity {result.max_complementarity:.1e}")
        print(f"plan: {written}" if written else f"no plan written: {result.failure}")
    if not result.success:
        print(f"error: {result.failure}", file=sys.stderr)
    return EXIT_OK if result.success else EXIT_FAILED


def cmd_audit(args) -> int:
    from trajopt.audit import audit, summary_line
    from trajopt.trajectory import Trajectory

    plan = Trajectory.load(args.plan)
    if plan.meta.get("scheme") == "recorded":
        raise UsageError(f"{args.plan!r} is a recorded (simulated) trajectory; audit takes a plan")
    result = audit(plan)
    result["plan"] = str(args.plan)
    if args.json:
        print(json.dumps(result))
    else:
        print(summary_line(result))
        for name, c in result["checks"].items():
            mark = "ok  " if c["passed"] else "FAIL"
            note = "" if c["applies"] else " (not applicable)"
            print(f"  {mark} {name:18s} {c['value']:.3g} (limit {c['limit']:g}){note}")
        for p in result["flight_phases"]:
            print(f"  flight {p['t_start_s']:.3f}-{p['t_end_s']:.3f} s: unexplained dv "
                  f"{p['unexplained_dv_mps']:.3g} m/s (horizontal {p['unexplained_dv_horizontal_mps']:.3g})")
    return EXIT_OK


def cmd_reproduce(args) -> int:
    from trajopt.reproduce import markdown_table, run_grid

    out = output_folder(args.out)
    rows = run_grid(out, args.robots, args.contacts, args.schemes, max_wall_time=args.max_wall_time,
                    plots=not args.no_plots, verbose=not args.json, workers=args.workers, address=args.address)
    solved = sum(bool(r["success"]) for r in rows)
    if args.json:
        print(json.dumps({"cells": len(rows), "solved": solved, "table": str(out / "reproduce.md"),
                          "csv": str(out / "reproduce.csv")}))
    else:
        print(markdown_table(rows))
        print(f"{solved}/{len(rows)} cells solved; table in {out / 'reproduce.md'}")
    return EXIT_OK if solved == len(rows) else EXIT_FAILED


def main(argv: list[str] | None = None) -> int:
    return _run(build_parser(), {"list": cmd_list, "solve": cmd_solve, "audit": cmd_audit,
                                      "reproduce": cmd_reproduce}, argv)
