"""The plan audit of every plan a study stored: docs/results/audit_matrix.json.

    python scripts/audit_table.py STUDY_FOLDER [--measured TEXT] [--out docs/results/audit_matrix.json]

STUDY_FOLDER holds ``results.sqlite`` and ``artefacts/plan_*.npz`` (``python -m validate study
--all``). One row per plan, sorted by robot, contact model and scheme: the audit's deepest
penetration on the plan's own interpolant, the largest contact force on a foot > 5 mm above
the ground (per robot weight), the largest unexplained CoM Δv over a flight phase, the failed
checks (``trajopt.audit.THRESHOLDS``), and the solve's wall time and iterations from the plan.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def audit_rows(folder: Path) -> list[dict]:
    from trajopt.audit import audit
    from trajopt.trajectory import Trajectory

    rows = []
    for path in sorted((folder / "artefacts").glob("plan_*.npz")):
        plan = Trajectory.load(path)
        meta = plan.meta
        verdict = audit(plan)
        rows.append({"robot": meta["robot"], "task": meta.get("task"), "contact": meta["contact"],
                     "scheme": meta["scheme"], "max_penetration_m": verdict["max_penetration_m"],
                     "off_ground_force_per_weight": verdict["off_ground_force_per_weight"],
                     "flight_dv_mps": verdict["flight_max_unexplained_dv_mps"],
                     "failed_checks": verdict["failed_checks"], "solve_time_s": meta["solve_time_s"],
                     "iterations": meta["iterations"]})
    rows.sort(key=lambda r: (r["robot"], r["task"] or "", r["contact"], r["scheme"]))
    return rows


def table(rows: list[dict], measured: str) -> dict:
    from assets.provenance import versions_line
    from trajopt.audit import THRESHOLDS

    versions = versions_line() + " (requirements/lock.txt)"
    passed = sum(not r["failed_checks"] for r in rows)
    return {
        "title": f"Plan audit of the study's {len(rows)} plans ({passed} pass every check)",
        "source": {"command": "python scripts/audit_table.py STUDY (plans of python -m validate study --all)",
                   "measured": measured, "machine": "any (the audit is deterministic)", "versions": versions},
        "notes": ("Limits (trajopt.audit.THRESHOLDS): penetration ≤ {max_penetration_m} m, force on a foot "
                  "> {off_ground_gap_m} m up ≤ {off_ground_force_per_weight} W, unexplained flight Δv ≤ "
                  "{flight_dv_mps} m/s. Euler and trapezoidal plans carry their node forces linearly "
                  "across the touch-down interval, so their interpolated force reaches a foot still in "
                  "the air; Hermite-Simpson hard plans (stance ties) keep it ≤ 1e-4 W.").format(**THRESHOLDS),
        "columns": ["robot", "contact", "scheme", "deepest penetration [cm]", "off-ground force [W]",
                    "flight Δv [m/s]", "audit", "solve [s]"],
        "rows": [[r["robot"], r["contact"], r["scheme"], f"{100 * r['max_penetration_m']:.2f}",
                  f"{r['off_ground_force_per_weight']:.2g}", f"{r['flight_dv_mps']:.3f}",
                  "**pass**" if not r["failed_checks"] else "fails " + ", ".join(r["failed_checks"]),
                  f"{r['solve_time_s']:.1f}"] for r in rows],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python scripts/audit_table.py", description=__doc__.splitlines()[0])
    parser.add_argument("study", help="a study folder with artefacts/plan_*.npz")
    parser.add_argument("--measured", default="(date and commit of the study run)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "results" / "audit_matrix.json"))
    args = parser.parse_args(argv)
    folder = Path(args.study)
    if not (folder / "artefacts").is_dir():
        print(f"error: {folder} has no artefacts/ folder (a study's output folder is needed)", file=sys.stderr)
        return 2
    sys.path.insert(0, str(ROOT))
    rows = audit_rows(folder)
    if not rows:
        print(f"error: {folder}/artefacts holds no plan_*.npz", file=sys.stderr)
        return 2
    from assets.outputs import write_text
    write_text(Path(args.out), json.dumps(table(rows, args.measured), indent=1, ensure_ascii=False) + "\n")
    print(f"wrote {args.out}: {len(rows)} plans")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
