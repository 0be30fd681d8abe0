"""The planner-speed tables of docs/results.md from the benchmarks' own JSON outputs.

    python scripts/planner_tables.py baseline BENCH.json [BENCH.json ...] --measured "..." [--out docs/results/planner_baseline.json]
    python scripts/planner_tables.py ideas IDEAS.json --measured "..." [--out docs/results/planner_ideas.json]
    python scripts/planner_tables.py library BENCH.json [...] --measured "..."          # planner_library.json
    python scripts/planner_tables.py library-random BENCH.json --measured "..."         # random_tasks_library.json
    python scripts/planner_tables.py library-schedule BENCH.json [...] --measured "..." # library_schedule.json
    python scripts/planner_tables.py library-starts STARTS.json [...] --measured "..."  # planner_library_starts.json
    python scripts/planner_tables.py blas IDEAS.json --measured "..."                   # planner_blas.json

``baseline`` takes ``python -m benchmarks.bench_planner baseline --json`` files (e.g. one per
robot group, run side by side) and writes one row per robot × contact model: now against the
old settings of the same run, with issue 16's target. ``ideas`` takes ``python -m
benchmarks.planner_ideas all --json`` and writes one row per idea and robot: the idea's
figure, its baseline from the same run, and the ratio. Versions and machine come from this
interpreter (run it in the benchmark's venv).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from assets.outputs import write_text  # noqa: E402
from assets.provenance import environment, table_source  # noqa: E402

#: issue 16's wall-clock targets (Hermite-Simpson, default N), s
TARGETS_S = {("planar_hopper", "soft"): 1, ("planar_hopper", "hard_noslip"): 5, ("planar_hopper", "hard_coulomb"): 5,
             ("biped", "soft"): 2, ("biped", "hard_noslip"): 10, ("biped", "hard_coulomb"): 10,
             ("hopper3d", "soft"): 5, ("hopper3d", "hard_noslip"): 20, ("hopper3d", "hard_coulomb"): 20}
ROBOT_ORDER = ("planar_hopper", "biped", "hopper3d")


def _loads(bench: dict) -> list[float]:
    m = bench.get("machine", {})
    return [v for v in (m.get("load_avg_1min"), m.get("load_avg_1min_end")) if v is not None]


def _load_note(loads) -> str:
    return f", load average {min(loads):.1f}-{max(loads):.1f} over the runs" if loads else ""


def _verdict(cell: dict) -> str:
    return "pass" if cell["audit_passed"] else "fails" if cell["audit_passed"] is not None else "-"


def _environment(benches: list[dict], commit: str | None) -> dict:
    """The benchmark's own record of its versions (``machine.environment``, newer runs), else
    this interpreter's; ``commit`` names the benchmarked commit where the record has none."""
    env = dict(benches[0].get("machine", {}).get("environment") or environment())
    if commit:
        env["git_commit"] = commit
    return env


def _cells(benches: list[dict], key: str) -> list[dict]:
    """The rows under ``key`` of every benchmark file, by robot, then contact model."""
    rows = [r for b in benches for r in b[key]]
    return sorted(rows, key=lambda r: (ROBOT_ORDER.index(r["robot"]), list(TARGETS_S).index((r["robot"], r["contact"]))))


def baseline(benches: list[dict], measured: str, env: dict) -> dict:
    rows = _cells(benches, "baseline")
    out, met = [], 0
    for r in rows:
        new, old = r["new"], r["old"]
        target = TARGETS_S[(r["robot"], r["contact"])]
        met += new["wall_s"] <= target
        out.append([r["robot"], r["contact"], str(r["repeats"]), f"{target:g}",
                    f"**{new['cpu_s']:.1f} / {new['wall_s']:.1f}**", f"{new['iterations']:.0f}", f"{new['cost']:.2f}",
                    _verdict(new), f"{old['cpu_s']:.1f} / {old['wall_s']:.1f}", f"{old['iterations']:.0f}",
                    f"{old['cost']:.2f}", _verdict(old), f"{r['cpu_ratio_new_over_old']:.2f}"])
    loads = [x for b in benches for x in _loads(b)]
    return {
        "title": (f"Hermite-Simpson from nothing at the task's N: now against the old settings, same run "
                  f"({met} of {len(rows)} within issue 16's target)"),
        "source": table_source("python -m benchmarks.bench_planner baseline --json F (per robot group, side by side)",
                               measured, env, _load_note(loads)),
        "notes": ("Target: issue 16's wall-clock bound, s. Old: no soft start (the hard solve starts from the task's "
                  "guess). Time: CPU / wall s of the whole solve from nothing, CasADi's build and the soft start "
                  "included, median of the repeats; cost: the NLP's objective. Audit: trajopt.audit on the plan "
                  "of the first repeat."),
        "columns": ["robot", "contact", "repeats", "target [s]", "now CPU / wall [s]", "iterations", "cost", "audit",
                    "old CPU / wall [s]", "iterations", "cost", "audit", "CPU now / old"],
        "rows": out,
    }


def _ms(d: dict) -> str:
    return f"Hessian {d['hess']:.2f} ms, Jacobian {d['jac']:.2f} ms"


def ideas(bench: dict, measured: str, env: dict) -> dict:
    rows = []
    for r in bench.get("build", []):
        rows.append([r["idea"], r["robot"], f"warm solver built in {r['warm_build_s']:.2f} s (same solution: "
                     f"{'yes' if r['same_solution'] else 'NO'})", f"{r['baseline_warm_build_s']:.2f} s "
                     f"(the first solver: {r['first_solver_build_s']:.2f} s)", f"{r['ratio']:.2f}"])
    for r in bench.get("heap", []):
        a, b = r["with_idea"], r["baseline"]
        rows.append([r["idea"], r["robot"], f"solve {a['solve_s']:.2f} s, system {a['sys_s']:.2f} s, "
                     f"{a['minor_faults'] / 1e3:.0f} k page faults", f"{b['solve_s']:.2f} s, {b['sys_s']:.2f} s, "
                     f"{b['minor_faults'] / 1e3:.0f} k (same plan: {'yes' if r['same_plan'] else 'NO'})",
                     f"{r['ratio']:.2f}"])
    for r in bench.get("codegen", []):
        rows.append([r["idea"], r["robot"], f"{_ms(r['eval_ms'])}; solve {r['solve']['solve_s']:.2f} s "
                     f"(evaluations {r['solve']['function_evals_s']:.2f} s); {r['source_mb']:.0f} MB of C compiled "
                     f"in {r['compile_s']:.0f} s", f"{_ms(r['baseline_eval_ms'])}; solve "
                     f"{r['baseline_solve']['solve_s']:.2f} s (evaluations {r['baseline_solve']['function_evals_s']:.2f} s)",
                     f"{r['ratio']:.2f}"])
    for r in bench.get("options", []):
        got, base = r["with_idea"], r["baseline"]
        cell = (f"not available ({got['error']})" if "error" in got else
                f"{got['solve_s']:.2f} s, {got['iterations']} iterations, cost {got['cost']:.2f}"
                + ("" if got["success"] else " (failed)"))
        rows.append([r["idea"], r["robot"], cell, f"{base['solve_s']:.2f} s, {base['iterations']} iterations, "
                     f"cost {base['cost']:.2f}", "-" if r["ratio"] is None else f"{r['ratio']:.2f}"])
    for r in bench.get("coarse", []):
        c, f, b = r["coarse"], r["fine"], r["baseline"]
        rows.append([r["idea"], r["robot"], f"{c['solve_s']:.2f} + {f['solve_s']:.2f} s, {c['iterations']} + "
                     f"{f['iterations']} iterations, cost {f['cost']:.2f}", f"{b['solve_s']:.2f} s, {b['iterations']} "
                     f"iterations, cost {b['cost']:.2f}", f"{r['ratio']:.2f}"])
    return {
        "title": "What each speed idea bought the planner (default tasks, soft, Hermite-Simpson, against the default in the same run)",
        "source": table_source("python -m benchmarks.planner_ideas all --json F", measured, env,
                               _load_note(_loads(bench))),
        "notes": ("Ratio: the idea's time over its baseline's (< 1 is faster). Solve times exclude CasADi's build "
                  "and are one IPOPT call with a free end (the first stage of trajopt.solve) except the heap and "
                  "coarse rows, which are whole solves; build, heap and options rows are medians of the repeats."),
        "columns": ["idea", "robot", "with the idea", "baseline (same run)", "ratio"],
        "rows": rows,
    }


def _seconds(x: float) -> str:
    """Two decimals below 10 s (a 1-s target needs them), one above."""
    return f"{x:.2f}" if x < 10 else f"{x:.1f}"


def _repeats(rows: list[dict], key: str) -> str:
    """The rows' repeat count, e.g. ``5``, or per robot, ``5 (planar_hopper, biped) / 1 (hopper3d)``
    (rows of older runs have no ``baseline_repeats``: 1)."""
    by_count: dict[int, list[str]] = {}
    for r in rows:
        robots = by_count.setdefault(int(r.get(key, 1)), [])
        if r["robot"] not in robots:
            robots.append(r["robot"])
    if len(by_count) == 1:
        return str(next(iter(by_count)))
    return " / ".join(f"{n} ({', '.join(robots)})" for n, robots in sorted(by_count.items(), reverse=True))


def _mode(cell: dict | None) -> str:
    """'wall s / iterations' of a library restart in another contact-schedule mode, or '-'."""
    if not cell:
        return "-"
    return f"{_seconds(cell['wall_s'])} / {cell['iterations']:.0f}"


def library(benches: list[dict], measured: str, env: dict) -> dict:
    rows = _cells(benches, "library")
    out = []
    for r in rows:
        cold, lib = r["cold"], r["library"]
        target = TARGETS_S[(r["robot"], r["contact"])]
        start = lib.get("started_from") or {}
        others = r.get("library_schedules") or {}
        out.append([r["robot"], r["contact"], f"{target:g}", f"{cold['cpu_s']:.1f} / {cold['wall_s']:.1f}",
                    f"{cold['iterations']:.0f}", f"{cold['cost']:.2f}", _verdict(cold),
                    f"**{_seconds(lib['cpu_s'])} / {_seconds(lib['wall_s'])}**", f"{lib['iterations']:.0f}", f"{lib['cost']:.2f}",
                    _verdict(lib), lib.get("contact_schedule") or "-", _mode(others.get("stance")), _mode(others.get("free")),
                    f"{start.get('contact', '-')} plan, goal {start.get('goal', '-')}",
                    f"{r['cpu_ratio_library_over_cold']:.2f}"])
    loads = [x for b in benches for x in _loads(b)]
    return {
        "title": (f"Library mode against from-nothing, Hermite-Simpson at the task's N, same run "
                  f"({sum(r['library']['wall_s'] <= TARGETS_S[(r['robot'], r['contact'])] for r in rows)} of "
                  f"{len(rows)} within issue 16's target in library mode)"),
        "source": table_source(f"python -m benchmarks.bench_planner library --repeats {_repeats(rows, 'repeats')} "
                               f"--baseline-repeats {_repeats(rows, 'baseline_repeats')} --json F (per robot group, "
                               "side by side)", measured, env, _load_note(loads)),
        "notes": ("From nothing: trajopt.solve's default (build included, a hard solve's soft start included), median "
                  f"of {_repeats(rows, 'baseline_repeats')} runs. Library: the same default task from the nearest plan of "
                  "a library of two tasks around it "
                  "(bench_planner.LIBRARY_GOALS, the default goal left out, solved first from nothing), with the "
                  f"solvers already built in the process (solve(shared_build=True)); median of {_repeats(rows, 'repeats')}; "
                  "time of the whole "
                  "call (transcription, cache look-up, loading the plan, the solve). Schedule: what of the "
                  "neighbour's contact schedule the hard restart held (solve(contact_schedule=...), the library's "
                  "default 'full'); stance only and free (the full complementarity NLP restarted, the library "
                  "before 2026-12-25): the same restart in those modes, same run, wall s / iterations, median. "
                  "Audit: trajopt.audit on the first plan."),
        "columns": ["robot", "contact", "target [s]", "from nothing CPU / wall [s]", "iterations", "cost", "audit",
                    "library CPU / wall [s]", "iterations", "cost", "audit", "schedule", "stance only",
                    "free restart", "started from", "CPU library / nothing"],
        "rows": out,
    }


def library_schedule(benches: list[dict], measured: str, env: dict) -> dict:
    """``bench_planner library-schedule --json`` files: one row per robot and hard contact."""
    rows = [r for b in benches for r in b["library_schedule"]]
    rows.sort(key=lambda r: (ROBOT_ORDER.index(r["robot"]), r["contact"]))
    out = []
    for r in rows:
        held, free = r["full"], r["free"]
        ratios = ("-" if r["cost_ratio_median"] is None else
                  f"{r['cost_ratio_median']:.4f} ({r['cost_ratio_min']:.3f}-{r['cost_ratio_max']:.3f})")
        out.append([r["robot"], r["contact"], str(r["tasks"]), f"**{held['solved']}/{r['tasks']}**",
                    f"{held['held']}/{r['tasks']}", f"**{_seconds(held['median_wall_s'])}** / {_seconds(held['max_wall_s'])}",
                    f"{held['median_iterations']:.0f}", f"{free['solved']}/{r['tasks']}",
                    f"{_seconds(free['median_wall_s'])} / {_seconds(free['max_wall_s'])}", f"{free['median_iterations']:.0f}",
                    ratios, f"{r['library_plans']} plans, {r['library_build_cpu_s']:.0f} s CPU"])
    loads = [x for b in benches for x in _loads(b)]
    return {
        "title": "Hard random tasks from a plan library: the neighbour's contact schedule held, against the full restart (Hermite-Simpson)",
        "source": table_source(f"python -m benchmarks.bench_planner library-schedule --tasks {_repeats(rows, 'tasks')} --json F "
                               "(per robot group, side by side)", measured, env, _load_note(loads)),
        "notes": ("The seeded task sets of bench_planner random with a hard contact model; each task from the nearest "
                  "plan of a grid library (bench_planner.LIBRARY_GRIDS, solved first from nothing), restarted from its "
                  "primal-dual point twice in one process: holding its contact schedule (contact_schedule='full', the "
                  "library's default; 'held': the plan was solved on it, the others fell back to the full restart) and "
                  "restarting the full complementarity NLP ('free'). Solved: converged within 2 cm of the goal. Wall s "
                  "of the whole call, median / slowest. Cost ratio: held over free, median (smallest-largest) over the "
                  "tasks both solved."),
        "columns": ["robot", "contact", "tasks", "held: solved", "held", "wall [s] median / slowest", "iterations",
                    "free restart: solved", "wall [s] median / slowest", "iterations", "cost held / free",
                    "library"],
        "rows": out,
    }


def library_random(benches: list[dict], measured: str, env: dict) -> dict:
    rows = [r for b in benches for r in b["library_random"]]
    rows.sort(key=lambda r: ROBOT_ORDER.index(r["robot"]))
    out = [[r["robot"], str(r["tasks"]), f"**{round(r['success_rate'] * r['tasks'])}/{r['tasks']}**",
            f"**{r['median_cpu_s']:.1f}**", f"{r['max_cpu_s']:.1f}",
            f"{round(r['cold_success_rate'] * r['tasks'])}/{r['tasks']}", f"{r['cold_median_cpu_s']:.1f}",
            f"{r['cold_max_cpu_s']:.1f}", f"{r['median_cost_ratio']:.3f} ({r['max_cost_ratio']:.2f})",
            f"{r['library_plans']} plans, {r['library_build_cpu_s']:.0f} s CPU"] for r in rows]
    loads = [x for b in benches for x in _loads(b)]
    return {
        "title": "Random task sets in library mode, soft contact + Hermite-Simpson",
        "source": table_source("python -m benchmarks.bench_planner library-random --tasks 20 --json F", measured, env,
                               _load_note(loads)),
        "notes": ("The task sets of bench_planner random (seeded); each task from the nearest plan of a grid library "
                  "(bench_planner.LIBRARY_GRIDS, solved first from nothing, its time apart), the solvers built once "
                  "per process, and the same task from nothing (trajopt.solve's default, its own build) in the "
                  "same run; success: converged within 2 cm of the goal; CPU of the whole call; cost ratio: the "
                  "library plan's cost over the plan from nothing, median (largest) over the tasks both solved."),
        "columns": ["robot", "tasks", "library: solved", "median CPU [s]", "slowest CPU [s]",
                    "from nothing: solved", "median CPU [s]", "slowest CPU [s]", "cost library / nothing",
                    "library"],
        "rows": out,
    }


def blas(bench: dict, measured: str, env: dict) -> dict:
    """``python -m benchmarks.planner_ideas blas --json``: one row per robot and load."""
    rows = []
    for r in bench["blas"]:
        a, b = r["with_idea"], r["baseline"]
        rows.append([r["robot"], r["idea"].rsplit(", ", 1)[-1], f"{a['solve_s']:.2f} / {a['cpu_s']:.2f}",
                     f"{b['solve_s']:.2f} / {b['cpu_s']:.2f}", f"{a['iterations']:.0f} / {b['iterations']:.0f}",
                     f"{r['cost_spread']:.1e}", f"{r['ratio']:.2f}"])
    return {
        "title": "MUMPS's OpenBLAS on one thread against two (default soft task, Hermite-Simpson, a child process per solve)",
        "source": table_source(f"python -m benchmarks.planner_ideas blas --repeats {_repeats(bench['blas'], 'repeats')} "
                               "--json F", measured, env, _load_note(_loads(bench))),
        "notes": ("Two threads: what every benchmark process ran until trajopt.blas pinned the copy of the library "
                  "MUMPS calls; one: the pin. Times: the solve's wall / CPU s (build excluded), median of the "
                  "repeats (side by side: of both children's), the settings alternating. Side by side: two such children at "
                  "once, as in a side-by-side benchmark run or two Ray workers. Cost spread: largest minus smallest objective over all the runs "
                  "of the row. Ratio: one thread's wall time over two threads'."),
        "columns": ["robot", "processes", "one thread wall / CPU [s]", "two threads wall / CPU [s]",
                    "iterations (one / two)", "cost spread", "ratio"],
        "rows": rows,
    }


def library_starts(benches: list[dict], measured: str, env: dict) -> dict:
    """``python -m benchmarks.library_starts --json`` files (e.g. one per process run side by
    side): one row per cell and way of starting."""
    starts = [r for b in benches for r in b["starts"]]
    loads = [v for b in benches for v in _loads(b)]
    out = []
    for r in starts:
        ok = r["success"].split("/")[0] == r["success"].split("/")[1]
        stages = " + ".join(str(i) for i in r["stage_iterations"])
        out.append([r["robot"], r["contact"], r["way"], r["success"],
                    f"{_seconds(r['wall_s'])} / {_seconds(r['cpu_s'])}", f"{r['iterations']:.0f} ({stages})",
                    f"{r['cost']:.2f}" if ok and r["cost"] is not None else f"- ({r['status']})",
                    f"{1e3 * r['goal_error_m']:.1f}" if ok else "-",
                    f"{r['wall_ratio']:.2f}" if "wall_ratio" in r else "1"])
    return {
        "title": "Ways to start a library solve, against the default primal-dual start in the same run (Hermite-Simpson, the task's N)",
        "source": table_source(f"python -m benchmarks.library_starts --repeats {_repeats(starts, 'repeats')} "
                               "--json F", measured, env, _load_note(loads)),
        "notes": ("The default task of each cell from a library of the two tasks of bench_planner.LIBRARY_GOALS "
                  "(solved from nothing in the same process, the solvers built once); wall / CPU of the whole call, "
                  "median of the repeats; iterations: median, and the first run's per stage (the goal steps: one "
                  "solve per step). Ways: see benchmarks/library_starts.py. Ratio: wall time over the primal-dual "
                  "start's (< 1 is faster)."),
        "columns": ["robot", "contact", "start", "solved", "wall / CPU [s]", "iterations (stages)", "cost",
                    "goal error [mm]", "wall / primal-dual"],
        "rows": out,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python scripts/planner_tables.py")
    parser.add_argument("what", choices=["baseline", "ideas", "library", "library-random", "library-schedule",
                                         "library-starts", "blas"])
    parser.add_argument("inputs", nargs="+")
    parser.add_argument("--measured", required=True, help="when and on which commit the benchmark ran")
    parser.add_argument("--out", default=None)
    parser.add_argument("--commit", default=None, help="the benchmarked commit, for runs that did not record it")
    args = parser.parse_args(argv)
    benches = [json.loads(Path(p).read_text()) for p in args.inputs]
    env = _environment(benches, args.commit)
    if args.what == "baseline":
        table, out = baseline(benches, args.measured, env), args.out or "docs/results/planner_baseline.json"
    elif args.what == "library":
        table, out = library(benches, args.measured, env), args.out or "docs/results/planner_library.json"
    elif args.what == "library-random":
        table, out = library_random(benches, args.measured, env), args.out or "docs/results/random_tasks_library.json"
    elif args.what == "library-schedule":
        table, out = library_schedule(benches, args.measured, env), args.out or "docs/results/library_schedule.json"
    elif args.what == "blas":
        table, out = blas(benches[0], args.measured, env), args.out or "docs/results/planner_blas.json"
    elif args.what == "library-starts":
        table, out = library_starts(benches, args.measured, env), args.out or "docs/results/planner_library_starts.json"
    else:
        table, out = ideas(benches[0], args.measured, env), args.out or "docs/results/planner_ideas.json"
    write_text(Path(out), json.dumps(table, indent=2, ensure_ascii=False) + "\n")
    print(f"wrote {out}: {len(table['rows'])} rows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
