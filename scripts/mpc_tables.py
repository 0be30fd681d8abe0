"""The MPC tables of docs/results.md from the benchmarks' own outputs.

    python scripts/mpc_tables.py quality RUN.json [RUN.json ...] --measured "..." [--out docs/results/mpc_quality.json]
    python scripts/mpc_tables.py speed BENCH.json --measured "..." [--out docs/results/mpc_speed.json]

``quality`` takes ``benchmarks.mpc_quality run`` outputs (one per preset, in column order) and
writes one row per replay (✓/✗ success, final goal error in m) plus the totals; ``speed`` takes
the last stdout line of ``benchmarks.bench_replay --json`` and writes one row per robot,
variant and preset with the real-time factor, its ratio to ``legacy`` in the same run and the
MPC's time shares. Versions and machine come from this interpreter (run it in the benchmark's
venv).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from assets.outputs import write_text  # noqa: E402
from assets.provenance import table_source  # noqa: E402


def _outcomes(row: dict) -> list[bool]:
    """Success from the plan's start, then from each perturbed start (mpc_quality --seeds)."""
    return [bool(row["full_success"])] + [bool(r["full_success"]) for r in row.get("perturbed") or []]


def quality(runs: list[dict], measured: str) -> dict:
    labels = [r["label"] for r in runs]
    keyed = [{(row["robot"], row["sim_contact"]): row for row in r["rows"]} for r in runs]
    rows, at_rest = [], {}
    for key in keyed[0]:
        cells = []
        for label, table in zip(labels, keyed):
            row = table[key]
            again = _outcomes(row)[1:]
            tail = f" ({sum(again)}/{len(again)})" if again else ""
            cells.append(f"{'✓' if row['full_success'] else '✗'} {row['full_final_goal_error_m']:.3f}{tail}")
            at_rest.setdefault(label, {}).setdefault(key[0], 0)
            at_rest[label][key[0]] += bool(row["full_success"])
        rows.append([key[0], key[1], *cells])
    totals, within, chance = [], [], []
    for label, table, run in zip(labels, keyed, runs):
        errs = [row["full_final_goal_error_m"] for row in table.values()]
        ok = sum(bool(row["full_success"]) for row in table.values())
        outcomes = [_outcomes(row) for row in table.values()]
        rate = ""
        if len(outcomes[0]) > 1:
            starts = len(outcomes[0])
            rate = f"; {sum(map(sum, outcomes)) / starts:.1f}/18 over {starts} starts"
            flips = sum(len(set(o)) > 1 for o in outcomes)
            chance.append(f"{label} {flips} of 18 (start noise {run.get('start_noise')})")
        totals.append(f"{ok}/{len(errs)}, {1e3 * statistics.median(errs):.1f} mm{rate}")
        within.append(f"{label} {sum(e <= 0.05 for e in errs)}")
    rows.append(["all", "successes / median final error", *totals])
    def mean_at_rest(table, robot):  # over the plan's start and the perturbed ones
        return sum(sum(o) / len(o) for o in (_outcomes(row) for (r, _), row in table.items() if r == robot))

    rest = "; ".join(f"{robot}: " + ", ".join(
        f"{label} {at_rest[label][robot]}" + (f" (mean {mean_at_rest(table, robot):.1f})"
                                              if any(row.get("perturbed") for row in table.values()) else "")
        for label, table in zip(labels, keyed)) + " of 6" for robot in at_rest[labels[0]])
    return {"title": "MPC on the 18 replays of the task-default plans: success (within 5 cm, standing at t_f) "
                     "and final goal error (m), per preset",
            "source": table_source("python -m benchmarks.mpc_quality run --plans DIR --label P --options "
                              "'{\"preset\": \"P\"}' (the MPC replay's default stop rule: a fall)", measured),
            "notes": f"Within 5 cm: {', '.join(within)} of 18. At rest per robot: {rest}."
                     + (f" In brackets: successes of the same replay from starts perturbed by N(0, σ²) in every "
                        f"qpos and qvel entry (benchmarks.mpc_quality --seeds); the last row's mean is over all "
                        f"starts. Replays whose outcome flips under the perturbation: {', '.join(chance)}."
                        if chance else ""),
            "columns": ["robot", "variant", *labels], "rows": rows}


def speed(bench: dict, measured: str) -> dict:
    cells = [c for c in bench["cells"] if c.get("controller") == "mpc"]
    rows = []
    for c in cells:
        ratio = "1 (baseline)" if c["preset"] == "legacy" else (
            f"{c['ratio_vs_legacy']:.1f}×" if c.get("ratio_vs_legacy") else "—")
        st = c.get("solve_time_s")
        share = ("— (env steps)" if c.get("rollout_s") is None or not st else
                 " / ".join(f"{100 * c[k] / st:.0f}%" for k in ("rollout_s", "linearize_s", "other_s")))
        rows.append([c["robot"], c["sim_contact"], c["preset"], f"{c['real_time_factor']:.3f}×", ratio, share])
    presets = ",".join(dict.fromkeys(c["preset"] for c in cells))  # as timed, in order
    return {"title": "MPC replay speed (real-time factor, median of the repeats; legacy timed in the same run)",
            "source": table_source("python -m benchmarks.bench_replay --robots planar_hopper,hopper3d,biped "
                              f"--sim-contacts mujoco,smooth --controllers mpc --mpc-presets {presets} "
                              "--repeats 3 --legacy-repeats 1 --plans DIR", measured),
            "notes": "Targets of the MPC issue: planar hopper under mujoco ≥ 1.0×, biped and 3D hopper ≥ 0.5×, "
                     "smooth ≥ 0.3×. Shares = of the solve time: rollouts / derivatives / the rest (backward "
                     "pass, bookkeeping: Python).",
            "columns": ["robot", "variant", "preset", "real time", "vs legacy (same run)", "rollouts / derivatives / other"],
            "rows": rows}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="scripts/mpc_tables.py")
    parser.add_argument("what", choices=["quality", "speed"])
    parser.add_argument("inputs", nargs="+")
    parser.add_argument("--measured", required=True, help="when, on which commit, under which load")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    if args.what == "quality":
        table = quality([json.loads(Path(p).read_text()) for p in args.inputs], args.measured)
        out = args.out or "docs/results/mpc_quality.json"
    else:
        text = Path(args.inputs[0]).read_text().strip().splitlines()[-1]
        table = speed(json.loads(text), args.measured)
        out = args.out or "docs/results/mpc_speed.json"
    write_text(Path(out), json.dumps(table, indent=1, ensure_ascii=False) + "\n")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
