"""The planner-speed tables of docs/results.md from the benchmarks' own JSON outputs.

    python scripts/planner_tables.py baseline BENCH.json [BENCH.json ...] --measured "..." [--out docs/results/planner_baseline.json]
    python scripts/planner_tables.py ideas IDEAS.json --measured "..." [--out docs/results/planner_ideas.json]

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


def baseline(benches: list[dict], measured: str, env: dict) -> dict:
    rows = [r for b in benches for r in b["baseline"]]
    rows.sort(key=lambda r: (ROBOT_ORDER.index(r["robot"]), list(TARGETS_S).index((r["robot"], r["contact"]))))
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python scripts/planner_tables.py")
    parser.add_argument("what", choices=["baseline", "ideas"])
    parser.add_argument("inputs", nargs="+")
    parser.add_argument("--measured", required=True, help="when and on which commit the benchmark ran")
    parser.add_argument("--out", default=None)
    parser.add_argument("--commit", default=None, help="the benchmarked commit, for runs that did not record it")
    args = parser.parse_args(argv)
    benches = [json.loads(Path(p).read_text()) for p in args.inputs]
    env = _environment(benches, args.commit)
    if args.what == "baseline":
        table, out = baseline(benches, args.measured, env), args.out or "docs/results/planner_baseline.json"
    else:
        table, out = ideas(benches[0], args.measured, env), args.out or "docs/results/planner_ideas.json"
    write_text(Path(out), json.dumps(table, indent=2, ensure_ascii=False) + "\n")
    print(f"wrote {out}: {len(table['rows'])} rows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
