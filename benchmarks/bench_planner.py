"""Planner benchmarks: solve times, iterations and success rates (medians of repeated runs).

    python -m benchmarks.bench_planner schemes   [--repeats 5]   # planar hop, soft, 4 schemes
    python -m benchmarks.bench_planner contacts  [--repeats 3]   # every robot x contact, Hermite-Simpson
    python -m benchmarks.bench_planner random    [--tasks 20]    # seeded random tasks per robot
    python -m benchmarks.bench_planner scaling                   # N = 25, 50, 100, 200 per scheme
    python -m benchmarks.bench_planner tasks     [--repeats 3] [--schemes S ...]  # the harder tasks, soft
    python -m benchmarks.bench_planner mx                        # textbook MX vs our SX, ratio
    python -m benchmarks.bench_planner baseline  [--repeats 5] [--robots R ...]  # robot x contact, HS: now vs old settings
    python -m benchmarks.bench_planner library   [--repeats 5] [--robots R ...]  # from nothing vs from a plan library
    python -m benchmarks.bench_planner library-random [--tasks 20]               # the random tasks from a plan library
    python -m benchmarks.bench_planner library-schedule [--tasks 20] [--contacts ...]  # hard random tasks: held schedule vs full restart
    python -m benchmarks.bench_planner all --json results/bench_planner.json

Times: ``solve_time_s`` is the solver's wall-clock (IPOPT iterations, excluding the one-off
CasADi build, reported as ``build_s``); ``solve_cpu_s`` is this process's CPU time over the
same span — IPOPT runs single-threaded here, so on a shared, loaded machine the CPU time is
the better estimate of the wall-clock on an idle one. Each figure is the median of the
repeats; the JSON records the load average.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def _solve(robot, contact="soft", scheme="hermite_simpson", warm=None, **task_kwargs):
    from trajopt.problem import Problem
    from trajopt.solve import solve

    t0 = time.perf_counter()
    problem = Problem.for_task(robot, contact=contact, **task_kwargs)
    result = solve(problem, scheme=scheme, warm_start=warm, max_wall_time=300)
    wall = time.perf_counter() - t0
    build = result.trajectory.meta.get("build_time_s") if result.trajectory is not None else float("nan")
    return result, wall, build


def _flight_drift(traj) -> float:
    from trajopt.model import RobotModel

    robot = RobotModel.for_plan(traj.meta)
    touchdown = int(np.argmax(np.linalg.norm(traj.contact_force[:, :, 2], axis=1) > 1.0))
    com_x = np.array([float(robot.com(q)[0]) for q in traj.q[: max(touchdown, 1)]])
    return float(np.max(np.abs(com_x - com_x[0])))


def _row(results, walls, builds, **extra):
    ok = [r.success for r in results]
    return {**extra, "success": f"{sum(ok)}/{len(ok)}",
            "solve_time_s": statistics.median(r.solve_time_s for r in results),
            "solve_cpu_s": statistics.median(r.solve_cpu_s for r in results),
            "wall_s": statistics.median(walls), "build_s": statistics.median(builds),
            "iterations": statistics.median(r.iterations for r in results),
            "goal_error_m": statistics.median(r.goal_error_m for r in results),
            "max_complementarity": max(r.max_complementarity for r in results)}


def bench_schemes(repeats: int) -> list[dict]:
    from trajopt.schemes import SCHEMES, get_scheme
    from assets.tasks import get_task

    rows = []
    for scheme in SCHEMES:
        nodes = get_task("planar_hopper").nodes * get_scheme(scheme).default_node_factor
        runs = [_solve("planar_hopper", scheme=scheme, nodes=nodes) for _ in range(repeats)]
        row = _row([r for r, _, _ in runs], [w for _, w, _ in runs], [b for _, _, b in runs],
                   robot="planar_hopper", contact="soft", scheme=scheme, nodes=nodes)
        traj = runs[0][0].trajectory
        row["flight_com_drift_m"] = _flight_drift(traj) if traj is not None else float("nan")
        rows.append(row)
        print(_fmt(row), flush=True)
    return rows


def bench_contacts(repeats: int) -> list[dict]:
    import assets
    from trajopt.contact import CONTACT_MODELS

    rows = []
    for robot in assets.ROBOTS:
        soft_plan = None
        for contact in CONTACT_MODELS:
            runs = [_solve(robot, contact=contact, warm=soft_plan) for _ in range(repeats)]
            if contact == "soft" and runs[0][0].success:
                soft_plan = runs[0][0].trajectory
            row = _row([r for r, _, _ in runs], [w for _, w, _ in runs], [b for _, _, b in runs],
                       robot=robot, contact=contact, scheme="hermite_simpson",
                       warm_start="soft" if contact != "soft" and soft_plan is not None else "none")
            rows.append(row)
            print(_fmt(row), flush=True)
    return rows


def random_tasks(robot: str, n: int, seed: int = 0) -> list[dict]:
    """The seeded random task set: planar hopper goals 0.4–1.5 m and start heights 0.1–0.4 m;
    3D hopper goals in the 0.8 m square [0, 0.8]²; biped goals 0.5–1.2 m."""
    rng = np.random.default_rng(seed)
    tasks = []
    for _ in range(n):
        if robot == "planar_hopper":
            tasks.append({"goal": [float(rng.uniform(0.4, 1.5))], "initial_height": float(rng.uniform(0.1, 0.4))})
        elif robot == "hopper3d":
            tasks.append({"goal": [float(v) for v in rng.uniform(0.0, 0.8, 2)]})
        else:
            tasks.append({"goal": [float(rng.uniform(0.5, 1.2))]})
    return tasks


def bench_random(n: int, robots, tol: float = 0.02, workers: int | None = None,
                 address: str | None = None) -> list[dict]:
    """The seeded random tasks of each robot as Ray tasks (soft, Hermite-Simpson, the task's
    nodes); success = converged within ``tol`` of the goal. CPU times are the workers' own."""
    from assets.engine import TaskRunner, ray_session, remote
    from trajopt.cells import solve_cell

    results: dict = {robot: {} for robot in robots}
    with ray_session(workers, address):
        task = remote(solve_cell)
        runner = TaskRunner(desc="random tasks")
        for robot in robots:
            for i, kw in enumerate(random_tasks(robot, n)):
                inputs = {"robot": robot, "contact": "soft", "scheme": "hermite_simpson", "max_wall_time_s": 300.0, **kw}
                runner.submit(task, inputs, label=(robot, i, kw), name=f"{robot} task {i}")
        for (robot, i, kw), result, error in runner.finished():
            m = result["metrics"] if result else {"success": False, "status": error, "goal_error_m": float("nan"),
                                                  "solve_time_s": float("nan"), "solve_cpu_s": float("nan")}
            ok = bool(m["success"] and m["goal_error_m"] <= tol)
            results[robot][i] = (ok, m["solve_cpu_s"])
            print(f"  {robot} task {i:2d} {kw}: {'ok' if ok else 'FAIL'} {m['status']} "
                  f"{m['solve_time_s']:.2f}s wall, {m['solve_cpu_s']:.2f}s CPU, goal err "
                  f"{100 * m['goal_error_m']:.2f} cm", flush=True)
    rows = []
    for robot in robots:
        outcomes = [results[robot][i][0] for i in range(n)]
        times = [results[robot][i][1] for i in range(n)]
        row = {"robot": robot, "contact": "soft", "scheme": "hermite_simpson", "tasks": n,
               "success_rate": sum(outcomes) / n, "median_solve_cpu_s": statistics.median(times),
               "max_solve_cpu_s": max(times)}
        rows.append(row)
        print(_fmt(row), flush=True)
    return rows


def bench_mx_vs_sx(repeats: int) -> list[dict]:
    """The same Hermite-Simpson soft hop built as a textbook MX graph of function calls
    (no expansion) against ours (one inlined SX graph), as a ratio measured in this run."""
    from trajopt.problem import Problem
    from trajopt.solve import solve

    times = {}
    for symbolic in ("SX", "MX"):
        runs = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            r = solve(Problem.for_task("planar_hopper", contact="soft"), scheme="hermite_simpson", symbolic=symbolic)
            runs.append((r, time.perf_counter() - t0))
        times[symbolic] = {"solve_time_s": statistics.median(r.solve_time_s for r, _ in runs),
                           "wall_s": statistics.median(w for _, w in runs),
                           "iterations": statistics.median(r.iterations for r, _ in runs),
                           "success": f"{sum(r.success for r, _ in runs)}/{repeats}"}
    row = {"SX": times["SX"], "MX": times["MX"],
           "solve_ratio_MX_over_SX": times["MX"]["solve_time_s"] / times["SX"]["solve_time_s"],
           "wall_ratio_MX_over_SX": times["MX"]["wall_s"] / times["SX"]["wall_s"]}
    print(json.dumps(row), flush=True)
    return [row]


def bench_scaling() -> list[dict]:
    from trajopt.schemes import SCHEMES

    rows = []
    for scheme in SCHEMES:
        for nodes in (25, 50, 100, 200):
            result, wall, build = _solve("planar_hopper", scheme=scheme, nodes=nodes)
            row = {"scheme": scheme, "nodes": nodes, "success": result.success, "status": result.status,
                   "iterations": result.iterations, "solve_time_s": result.solve_time_s,
                   "solve_cpu_s": result.solve_cpu_s,
                   "time_per_iteration_ms": 1e3 * result.solve_time_s / max(result.iterations, 1), "build_s": build}
            rows.append(row)
            print(_fmt(row), flush=True)
    return rows


#: the planner as issue 16 found it (``baseline``): a hard-contact solve starts from the task's
#: guess, not from the soft plan (the default soft solve is unchanged: its rows measure the
#: run's noise)
OLD_SETTINGS = {"soft_start": False}


def bench_baseline(repeats: int, robots, contacts=None) -> list[dict]:
    """Hermite-Simpson at the task's default N per robot × contact model, solved from nothing
    (as ``python -m trajopt solve`` does), with the current settings and the old ones
    (``OLD_SETTINGS``) in the same run, alternating, median of ``repeats``. A hard solve's time
    includes its soft start. Also the plan's audit verdict and deepest penetration."""
    from trajopt.audit import audit
    from trajopt.contact import CONTACT_MODELS
    from trajopt.problem import Problem
    from trajopt.solve import solve

    rows = []
    for robot in robots:
        for contact in contacts or CONTACT_MODELS:
            runs = {"new": [], "old": []}
            for _ in range(repeats):
                for which, settings in (("new", {}), ("old", OLD_SETTINGS)):
                    runs[which].append(_timed(lambda: solve(Problem.for_task(robot, contact=contact),
                                                            scheme="hermite_simpson", max_wall_time=600,
                                                            **settings)))
            row = {"robot": robot, "contact": contact, "repeats": repeats}
            for which, rs in runs.items():
                traj = rs[0][0].trajectory
                verdict = audit(traj) if traj is not None else None
                row[which] = {"success": f"{sum(r.success for r, _, _ in rs)}/{repeats}",
                              "wall_s": statistics.median(w for _, w, _ in rs),
                              "cpu_s": statistics.median(c for _, _, c in rs),
                              "iterations": statistics.median(r.iterations for r, _, _ in rs),
                              "cost": rs[0][0].cost,
                              "audit_passed": verdict["passed"] if verdict else None,
                              "max_penetration_m": verdict["max_penetration_m"] if verdict else None}
            row["wall_ratio_new_over_old"] = row["new"]["wall_s"] / row["old"]["wall_s"]
            row["cpu_ratio_new_over_old"] = row["new"]["cpu_s"] / row["old"]["cpu_s"]
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


#: library mode (bench_library): the library's tasks around each robot's default goal (the
#: default itself left out), and the grids of the random-task suites (goal × start height)
LIBRARY_GOALS = {"planar_hopper": ([0.8], [1.2]), "biped": ([0.8], [1.2]), "hopper3d": ([0.4, 0.6], [0.6, 0.4])}
LIBRARY_GRIDS = {"planar_hopper": ([[0.5], [0.9], [1.3]], [0.15, 0.35]), "biped": ([[0.6], [0.9], [1.2]], [None]),
                 "hopper3d": ([[0.2, 0.2], [0.2, 0.6], [0.6, 0.2], [0.6, 0.6]], [None])}


def _timed(call):
    t0, c0 = time.perf_counter(), time.process_time()
    result = call()
    return result, time.perf_counter() - t0, time.process_time() - c0


def summarize_runs(runs) -> dict:
    """Runs of one call, ``(result, wall, cpu)`` triples of ``_timed``: successes, median wall /
    CPU s and iterations, and the first run's cost and goal error."""
    first = runs[0][0]
    return {"success": f"{sum(r.success for r, _, _ in runs)}/{len(runs)}",
            "wall_s": statistics.median(w for _, w, _ in runs), "cpu_s": statistics.median(c for _, _, c in runs),
            "iterations": statistics.median(r.iterations for r, _, _ in runs), "cost": first.cost,
            "goal_error_m": first.goal_error_m}


def build_library(robot: str, contact: str, folder: Path, max_wall_time: float = 600, **solve_kwargs):
    """Solve the tasks of ``LIBRARY_GOALS[robot]`` from nothing into ``folder`` (the solvers
    built once, ``solve(shared_build=True)``); the ``PlanLibrary`` and one row per task (goal,
    success, wall / CPU s, iterations)."""
    from trajopt.library import PlanLibrary
    from trajopt.problem import Problem
    from trajopt.solve import solve

    built = []
    for i, goal in enumerate(LIBRARY_GOALS[robot]):
        r, wall, cpu = _timed(lambda: solve(Problem.for_task(robot, contact=contact, goal=goal),
                                            max_wall_time=max_wall_time, shared_build=True, **solve_kwargs))
        built.append({"goal": goal, "success": r.success, "wall_s": wall, "cpu_s": cpu, "iterations": r.iterations})
        if r.success:
            r.trajectory.save(Path(folder) / f"{contact}_{i}.npz")
    return PlanLibrary(folder), built


def build_grid_library(robot: str, contact: str, folder: Path, max_wall_time: float):
    """Solve the tasks of ``LIBRARY_GRIDS[robot]`` (goals × start heights) from nothing into
    ``folder``, the solvers built once (``solve(shared_build=True)``); the ``PlanLibrary`` and
    one row per task (goal, start height, success, CPU s)."""
    from trajopt.library import PlanLibrary
    from trajopt.problem import Problem
    from trajopt.solve import solve

    goals, heights = LIBRARY_GRIDS[robot]
    grid = []
    for i, (goal, height) in enumerate(itertools.product(goals, heights)):
        r, _, cpu = _timed(lambda: solve(Problem.for_task(robot, contact=contact, goal=goal, initial_height=height),
                                         shared_build=True, max_wall_time=max_wall_time))
        grid.append({"goal": goal, "initial_height": height, "success": r.success, "cpu_s": cpu})
        if r.success:
            r.trajectory.save(Path(folder) / f"grid_{i}.npz")
    return PlanLibrary(folder), grid


def bench_library(repeats: int, robots, contacts=None, baseline_repeats: int = 1, schedules: bool = True) -> list[dict]:
    """Library mode against the default, per robot × contact model (HS, the task's N), in one
    process: the default task solved from nothing (``baseline_repeats``, the times of
    ``baseline``), then the tasks of ``LIBRARY_GOALS`` solved from nothing into a plan library
    (``solve(shared_build=True)``: the first builds the solvers), then the default task
    ``repeats`` times from the library's nearest plan (``trajopt.library.solve_from_library``,
    the solvers already built). Times are wall / CPU of the whole call: transcription, cache
    look-up, loading the library plan, the solve; a hard solve from nothing includes its soft
    start. Also cost, goal error and the audit of both plans. With ``schedules``, a hard cell's
    library restart is also timed in the other ``solve(contact_schedule=...)`` modes
    (``library_schedules``; the default mode is ``LIBRARY_CONTACT_SCHEDULE``)."""
    import tempfile

    from trajopt.audit import audit
    from trajopt.contact import CONTACT_MODELS
    from trajopt.library import LIBRARY_CONTACT_SCHEDULE, solve_from_library
    from trajopt.problem import Problem
    from trajopt.solve import CONTACT_SCHEDULES, SOLVER_CACHE, solve

    def summary(runs):
        first = runs[0][0]
        verdict = audit(first.trajectory) if first.trajectory is not None else None
        return {**summarize_runs(runs), "audit_passed": verdict["passed"] if verdict else None,
                "audit_failed_checks": verdict["failed_checks"] if verdict else None,
                "contact_schedule": first.trajectory.meta.get("contact_schedule") if first.trajectory else None}

    rows = []
    for robot in robots:
        with tempfile.TemporaryDirectory(prefix=f"library_{robot}_") as folder:
            for contact in contacts or CONTACT_MODELS:
                SOLVER_CACHE.clear()
                cold = [_timed(lambda: solve(Problem.for_task(robot, contact=contact), max_wall_time=600))
                        for _ in range(baseline_repeats)]
                library, built = build_library(robot, contact, Path(folder))
                warm = [_timed(lambda: solve_from_library(Problem.for_task(robot, contact=contact), library,
                                                          max_wall_time=600)) for _ in range(repeats)]
                # the other contact-schedule modes of a hard restart, the same library and solvers
                modes = ([m for m in CONTACT_SCHEDULES if m != LIBRARY_CONTACT_SCHEDULE]
                         if schedules and Problem.for_task(robot, contact=contact).contact.hard else [])
                others = {mode: [_timed(lambda: solve_from_library(Problem.for_task(robot, contact=contact), library,
                                                                   max_wall_time=600, contact_schedule=mode))
                                 for _ in range(repeats)] for mode in modes}
                start = warm[0][0].trajectory.meta.get("warm_start_from") if warm[0][0].trajectory else None
                row = {"robot": robot, "contact": contact, "repeats": repeats, "baseline_repeats": baseline_repeats,
                       "cold": summary(cold),
                       "library": {**summary(warm), "started_from": start,
                                   "build_reused": all(r.trajectory.meta.get("build_reused") for r, _, _ in warm
                                                       if r.trajectory is not None)},
                       "library_schedule": LIBRARY_CONTACT_SCHEDULE,
                       "library_schedules": {mode: summary(runs) for mode, runs in others.items()},
                       "library_tasks": built}
                row["cpu_ratio_library_over_cold"] = row["library"]["cpu_s"] / row["cold"]["cpu_s"]
                rows.append(row)
                print(json.dumps(row), flush=True)
    return rows


def bench_library_random(n: int, robots, tol: float = 0.02) -> list[dict]:
    """The seeded random tasks (``random_tasks``, soft) in library mode, in one process: a
    library of ``LIBRARY_GRIDS`` tasks solved from nothing first (timed apart), then each task
    from its nearest library plan (the library does not grow, so the order does not matter),
    and, as the baseline of the same run, each task from nothing as ``trajopt solve`` does
    (its own build, no cache): success, CPU and the plan's cost against the library's."""
    import tempfile

    from trajopt.library import solve_from_library
    from trajopt.problem import Problem
    from trajopt.solve import SOLVER_CACHE, solve

    rows = []
    for robot in robots:
        SOLVER_CACHE.clear()
        with tempfile.TemporaryDirectory(prefix=f"library_{robot}_") as folder:
            library, grid = build_grid_library(robot, "soft", Path(folder), max_wall_time=300)
            outcomes, cpus, cold_ok, cold_cpus, cost_ratios = [], [], [], [], []
            for i, kw in enumerate(random_tasks(robot, n)):
                r, wall, cpu = _timed(lambda: solve_from_library(Problem.for_task(robot, **kw), library,
                                                                 max_wall_time=300))
                c, _, c_cpu = _timed(lambda: solve(Problem.for_task(robot, **kw), max_wall_time=300))
                ok = bool(r.success and r.goal_error_m <= tol)
                outcomes.append(ok)
                cpus.append(cpu)
                cold_ok.append(bool(c.success and c.goal_error_m <= tol))
                cold_cpus.append(c_cpu)
                if ok and cold_ok[-1]:
                    cost_ratios.append(r.cost / c.cost)
                print(f"  {robot} task {i:2d} {kw}: library {'ok' if ok else 'FAIL'} {r.iterations} it "
                      f"{cpu:.2f}s CPU cost {r.cost:.3f}; from nothing {'ok' if cold_ok[-1] else 'FAIL'} "
                      f"{c.iterations} it {c_cpu:.2f}s CPU cost {c.cost:.3f}", flush=True)
        row = {"robot": robot, "contact": "soft", "scheme": "hermite_simpson", "tasks": n, "mode": "library",
               "success_rate": sum(outcomes) / n, "median_cpu_s": statistics.median(cpus), "max_cpu_s": max(cpus),
               "cold_success_rate": sum(cold_ok) / n, "cold_median_cpu_s": statistics.median(cold_cpus),
               "cold_max_cpu_s": max(cold_cpus),
               "median_cost_ratio": statistics.median(cost_ratios) if cost_ratios else float("nan"),
               "max_cost_ratio": max(cost_ratios) if cost_ratios else float("nan"),
               "library_plans": sum(g["success"] for g in grid), "library_build_cpu_s": sum(g["cpu_s"] for g in grid)}
        rows.append(row)
        print(_fmt(row), flush=True)
    return rows


def bench_library_schedule(n: int, robots, contacts=("hard_noslip", "hard_coulomb"), tol: float = 0.02) -> list[dict]:
    """Hard contacts: the seeded random tasks (``random_tasks``) from the nearest plan of a grid
    library (``LIBRARY_GRIDS``, solved from nothing first), each restarted twice in one process
    from the same neighbour: holding its contact schedule (``solve(contact_schedule="full")``,
    the library default) and restarting the full NLP (``"free"``, the library before it).
    Per task: success (converged within ``tol`` of the goal), iterations, wall / CPU s, which
    schedule the plan was solved on (a held schedule that fails falls back to the full
    restart), and the cost of the held plan over the full restart's."""
    import tempfile

    from trajopt.library import solve_from_library
    from trajopt.problem import Problem
    from trajopt.solve import SOLVER_CACHE

    rows = []
    for robot, contact in itertools.product(robots, contacts):
        SOLVER_CACHE.clear()
        with tempfile.TemporaryDirectory(prefix=f"schedule_{robot}_") as folder:
            library, grid = build_grid_library(robot, contact, Path(folder), max_wall_time=600)
            tasks = []
            for i, kw in enumerate(random_tasks(robot, n)):
                task = {"task": kw}
                for mode in ("full", "free"):
                    r, wall, cpu = _timed(lambda: solve_from_library(Problem.for_task(robot, contact=contact, **kw),
                                                                     library, max_wall_time=600,
                                                                     contact_schedule=mode))
                    task[mode] = {"success": bool(r.success and r.goal_error_m <= tol), "iterations": r.iterations,
                                  "wall_s": wall, "cpu_s": cpu, "cost": r.cost if np.isfinite(r.cost) else None,
                                  "schedule": r.trajectory.meta.get("contact_schedule") if r.trajectory else None}
                held, free = task["full"], task["free"]
                if held["success"] and free["success"]:
                    task["cost_ratio"] = held["cost"] / free["cost"]
                tasks.append(task)
                print(f"  {robot} {contact} task {i:2d} {kw}: held {'ok' if held['success'] else 'FAIL'} "
                      f"({held['schedule']}) {held['iterations']} it {held['wall_s']:.2f}s; full restart "
                      f"{'ok' if free['success'] else 'FAIL'} {free['iterations']} it {free['wall_s']:.2f}s; "
                      f"cost ratio {task.get('cost_ratio', float('nan')):.4f}", flush=True)
        ratios = [t["cost_ratio"] for t in tasks if "cost_ratio" in t]
        row = {"robot": robot, "contact": contact, "scheme": "hermite_simpson", "tasks": n,
               "library_plans": sum(g["success"] for g in grid), "library_build_cpu_s": sum(g["cpu_s"] for g in grid)}
        for mode in ("full", "free"):
            runs = [t[mode] for t in tasks]
            row[mode] = {"solved": sum(r["success"] for r in runs),
                         "median_wall_s": statistics.median(r["wall_s"] for r in runs),
                         "max_wall_s": max(r["wall_s"] for r in runs),
                         "median_cpu_s": statistics.median(r["cpu_s"] for r in runs),
                         "median_iterations": statistics.median(r["iterations"] for r in runs)}
        row["full"]["held"] = sum(t["full"]["schedule"] == "full" for t in tasks)
        row["cost_ratio_median"] = statistics.median(ratios) if ratios else None
        row["cost_ratio_min"] = min(ratios) if ratios else None
        row["cost_ratio_max"] = max(ratios) if ratios else None
        row["task_rows"] = tasks
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "task_rows"}), flush=True)
    return rows


def _fmt(row: dict) -> str:
    return "  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items())


def machine() -> dict:
    from assets.provenance import environment

    return {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
            "load_avg_1min": os.getloadavg()[0], "environment": environment()}


#: a stance carries at least this normal force (a hard-contact foot skimming the ground unloaded
#: within the gap is in flight), N
STANCE_FORCE_N = 5.0
HARDER_TASKS = (("planar_hopper", "hop_far"), ("planar_hopper", "step_up"), ("hopper3d", "hop_around"),
                ("biped", "walk"))


def bench_tasks(repeats: int, schemes=("hermite_simpson",), contacts=("soft",), robots=None) -> list[dict]:
    """The harder tasks of ``assets.tasks`` (their own goal, horizon, nodes and scene), per
    contact model and scheme (the scheme's default node factor; hard contacts start from the
    soft plan, as ``solve``'s default soft start): median solve wall and CPU time, iterations,
    success (the harder-tasks issue's bar: ≤ 60 s each for soft), and from the first repeat's
    plan the stance phases per foot (within 5 mm of the ground and loaded with ≥ STANCE_FORCE_N),
    the flight phases (no stance ≥ 40 ms, the start's drop included) on the plan's own
    interpolant, the biped's footsteps (:func:`validate.metrics.footstep_sequence`) and the plan
    audit's verdict (failed checks)."""
    from assets.tasks import get_task
    from trajopt.audit import audit
    from trajopt.schemes import get_scheme
    from validate.metrics import alternations, footstep_sequence, plan_flight_count, plan_stance_phases

    rows = []
    for (robot, task), contact, scheme in itertools.product(HARDER_TASKS, contacts, schemes):
        if robots is not None and robot not in robots:
            continue
        nodes = get_task(robot, task).nodes * get_scheme(scheme).default_node_factor
        walls, cpus, iters, ok, first = [], [], [], [], None
        for _ in range(repeats):
            res, _, _ = _solve(robot, contact=contact, task=task, scheme=scheme, nodes=nodes)
            cpus.append(res.solve_cpu_s)  # the solver's own wall and CPU time (no problem build)
            walls.append(res.solve_time_s)
            iters.append(res.iterations)
            ok.append(bool(res.success))
            first = first or res
        row = {"robot": robot, "task": task, "contact": contact, "scheme": scheme, "nodes": nodes,
               "solve_time_s": statistics.median(walls), "solve_cpu_s": statistics.median(cpus),
               "iterations": statistics.median(iters), "successes": sum(ok), "repeats": repeats,
               "goal_error_m": first.goal_error_m}
        if first.trajectory is not None:
            stances = plan_stance_phases(first.trajectory, min_force_N=STANCE_FORCE_N)
            row["stances_per_foot"] = [len(p) for p in stances]
            row["flights"] = plan_flight_count(first.trajectory, stances)
            if len(stances) > 1:
                row["footsteps"] = footstep_sequence(first.trajectory, stances)
                row["alternations"] = alternations(row["footsteps"])
            verdict = audit(first.trajectory)
            row["audit_failed_checks"] = verdict["failed_checks"]
        rows.append(row)
        print(f"{robot:14s} {task:11s} {contact:12s} {scheme:16s} solve {row['solve_time_s']:6.1f} s wall, "
              f"{row['solve_cpu_s']:6.1f} s CPU, {row['iterations']:.0f} iterations, {sum(ok)}/{repeats} solved, "
              f"stances {row.get('stances_per_foot')}, flights {row.get('flights')}, footsteps {row.get('footsteps')}, "
              f"audit failed {row.get('audit_failed_checks')}", file=sys.stderr, flush=True)
    return rows


def main(argv=None) -> int:
    import assets
    from trajopt.contact import CONTACT_MODELS
    from trajopt.schemes import SCHEMES

    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_planner")
    parser.add_argument("what", choices=["schemes", "contacts", "random", "scaling", "mx", "baseline", "tasks",
                                         "library", "library-random", "library-schedule", "all"])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--baseline-repeats", type=int, default=1,
                        help="library: runs of each default task from nothing (a hard 3D cell takes minutes)")
    parser.add_argument("--tasks", type=int, default=20)
    parser.add_argument("--workers", type=int, default=None, help="random tasks: CPUs of the local Ray")
    parser.add_argument("--address", default=None, help="random tasks: join a Ray cluster")
    parser.add_argument("--robots", nargs="+", default=list(assets.ROBOTS), choices=list(assets.ROBOTS))
    parser.add_argument("--contacts", nargs="+", default=None, choices=list(CONTACT_MODELS),
                        help="baseline, tasks: these contact models only (tasks: default soft)")
    parser.add_argument("--schemes", nargs="+", default=["hermite_simpson"], choices=list(SCHEMES),
                        help="tasks: these schemes")
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    out = {"machine": machine()}
    if args.what in ("schemes", "all"):
        out["schemes"] = bench_schemes(args.repeats)
    if args.what in ("contacts", "all"):
        out["contacts"] = bench_contacts(max(1, min(args.repeats, 3)))
    if args.what in ("random", "all"):
        out["random"] = bench_random(args.tasks, args.robots, workers=args.workers, address=args.address)
    if args.what in ("mx", "all"):
        out["mx_vs_sx"] = bench_mx_vs_sx(max(1, min(args.repeats, 3)))
    if args.what in ("baseline", "all"):
        out["baseline"] = bench_baseline(args.repeats, args.robots, args.contacts)
    if args.what in ("library", "all"):
        out["library"] = bench_library(args.repeats, args.robots, args.contacts, args.baseline_repeats)
    if args.what in ("library-random", "all"):
        out["library_random"] = bench_library_random(args.tasks, args.robots)
    if args.what in ("library-schedule", "all"):
        out["library_schedule"] = bench_library_schedule(args.tasks, args.robots,
                                                         args.contacts or ("hard_noslip", "hard_coulomb"))
    if args.what in ("tasks", "all"):
        out["tasks"] = bench_tasks(max(1, min(args.repeats, 3)), args.schemes, args.contacts or ("soft",), args.robots)
    if args.what in ("scaling", "all"):
        out["scaling"] = bench_scaling()
    return finish(out, args.json)


def finish(out: dict, json_path: str | None) -> int:
    """Notes the load at the end, writes ``out`` to ``json_path`` (atomically, if given) and
    prints it as one JSON line (the last line of stdout, which ``python -m benchmarks`` keeps)."""

    from assets.outputs import write_text

    out["machine"]["load_avg_1min_end"] = os.getloadavg()[0]
    if json_path:
        write_text(Path(json_path), json.dumps(out, indent=1, default=float))
    print(json.dumps(out, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
