"""The full study matrix's tables for docs/results, from a finished study's ``<robot>/study.json``.

    python scripts/matrix_tables.py STUDY_DIR --measured "2026-12-17 21:17-22:05 UTC" \\
        --wall "48 min" --commit 57e5d19 [--write]

Writes (with ``--write``; else prints) ``docs/results/study_matrix_<robot>.json`` per robot —
MPC successes (within 5 cm of the goal and standing at t_f) per plan contact model × scheme,
of the six simulator variants, with the other controllers' totals and the per-variant counts
in the notes — and ``docs/results/study_matrix_summary.json``: per robot and controller the
successes, the runs within 5 cm, the median final goal error, and the one-interval base
defect under the matched ``smooth`` variant against MuJoCo's (discretisation against contact
model). ``scripts/results_doc.py --write`` then renders them into docs/results.md.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from envs import SIM_CONTACTS as VARIANTS  # noqa: E402
from trajopt.contact import CONTACT_MODELS as CONTACTS  # noqa: E402
from trajopt.schemes import SCHEMES  # noqa: E402
from validate.metrics import SUCCESS_RADIUS_M as WITHIN_M  # noqa: E402
from validate.study import STUDY_CONTROLLERS as CONTROLLERS  # noqa: E402

ROBOT_TITLES = {"planar_hopper": "Planar hopper", "hopper3d": "3D hopper", "biped": "Biped"}


def _ok(rows):
    return [r for r in rows if r.get("status") == "ok"]


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def _cm(x):
    return "—" if x is None else f"{100 * x:.1f} cm"


def robot_table(robot: str, rows: list, source: dict) -> dict:
    replays = _ok(rows)
    failed_solves = sorted({r["plan_id"] for r in rows if r.get("status") == "solve_failed"})
    mpc = [r for r in replays if r["controller"] == "mpc"]
    table = []
    for contact in CONTACTS:
        line = [contact]
        for scheme in SCHEMES:
            cell = [r for r in mpc if r["plan_contact"] == contact and r["plan_scheme"] == scheme]
            line.append(f"{sum(bool(r['success']) for r in cell)}/{len(cell)}" if cell else "no plan")
        cell = [r for r in mpc if r["plan_contact"] == contact]
        line.append(f"{sum(bool(r['success']) for r in cell)}/{len(cell)}")
        table.append(line)
    line = ["all contacts"]
    for scheme in SCHEMES:
        cell = [r for r in mpc if r["plan_scheme"] == scheme]
        line.append(f"{sum(bool(r['success']) for r in cell)}/{len(cell)}")
    line.append(f"{sum(bool(r['success']) for r in mpc)}/{len(mpc)}")
    table.append(line)
    totals = []
    for ctrl in CONTROLLERS:
        mine = [r for r in replays if r["controller"] == ctrl]
        near = sum((r.get("final_goal_error_m") or 1e9) <= WITHIN_M for r in mine)
        totals.append(f"{ctrl} {sum(bool(r['success']) for r in mine)}/{len(mine)} (within 5 cm {near})")
    per_variant = []
    for v in VARIANTS:
        mine = [r for r in mpc if r["sim_contact"] == v]
        per_variant.append(f"{v} {sum(bool(r['success']) for r in mine)}/{len(mine)}")
    notes = (f"Successes (within 5 cm and standing at t_f): {'; '.join(totals)}. MPC per variant: "
             f"{', '.join(per_variant)}.")
    if failed_solves:
        notes += f" Plans that did not solve (no replays): {', '.join(failed_solves)}."
    return {"title": f"{ROBOT_TITLES[robot]}, the full matrix: MPC successes (within 5 cm and standing) per plan, "
                     f"of the 6 simulator variants",
            "source": source, "notes": notes,
            "columns": ["plan contact", *SCHEMES, "all schemes"], "rows": table}


def summary_table(by_robot: dict, source: dict) -> dict:
    rows = []
    for robot, all_rows in by_robot.items():
        replays = _ok(all_rows)
        plans = {r["plan_id"] for r in all_rows}
        solved = {r["plan_id"] for r in replays}
        # the matched case is the soft plans under `smooth` (the planner's own contact law)
        defect = {v: _median([r.get("interval_base_defect_rms_m") for r in replays
                              if r["controller"] == "open_loop" and r["sim_contact"] == v
                              and r["plan_contact"] == "soft"]) for v in ("smooth", "mujoco")}
        for ctrl in CONTROLLERS:
            mine = [r for r in replays if r["controller"] == ctrl]
            rows.append([ROBOT_TITLES[robot], ctrl, f"{len(solved)}/{len(plans)}",
                         f"{sum(bool(r['success']) for r in mine)}/{len(mine)}",
                         str(sum((r.get("final_goal_error_m") or 1e9) <= WITHIN_M for r in mine)),
                         _cm(_median([r.get("final_goal_error_m") for r in mine])),
                         f"{1e3 * defect['smooth']:.2f} / {1e3 * defect['mujoco']:.2f} mm"
                         if defect["smooth"] is not None and defect["mujoco"] is not None else "—"])
    return {"title": "The full matrix, all three robots: 3 contact models × 4 schemes × 6 simulator variants per "
                     "controller",
            "source": source,
            "notes": "Success = within 5 cm of the goal and standing at t_f. The last column is the median "
                     "one-interval base defect of the soft plans (each plan interval simulated from the plan's own "
                     "node, open loop) under the matched `smooth` variant (the planner's contact law: the "
                     "discretisation alone) and under `mujoco` (discretisation plus contact model).",
            "columns": ["robot", "controller", "plans solved", "successes", "within 5 cm",
                        "median final goal error", "soft plans' interval defect smooth / mujoco"],
            "rows": rows}


def transfer_table(by_robot: dict, source: dict) -> dict:
    """MPC successes per robot × plan contact model (rows) and simulator variant (columns), of
    the 4 schemes' plans: which planning model transfers to which simulator."""
    rows = []
    for robot, all_rows in by_robot.items():
        mpc = [r for r in _ok(all_rows) if r["controller"] == "mpc"]
        for contact in CONTACTS:
            line = [ROBOT_TITLES[robot], contact]
            for v in VARIANTS:
                cell = [r for r in mpc if r["plan_contact"] == contact and r["sim_contact"] == v]
                line.append(f"{sum(bool(r['success']) for r in cell)}/{len(cell)}")
            rows.append(line)
    return {"title": "Which planning contact model transfers to which simulator: MPC successes of the 4 schemes' "
                     "plans", "source": source,
            "notes": "Success = within 5 cm of the goal and standing at t_f; one run per cell.",
            "columns": ["robot", "plan contact", *VARIANTS], "rows": rows}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("study", type=Path)
    p.add_argument("--measured", required=True)
    p.add_argument("--wall", required=True)
    p.add_argument("--commit", required=True)
    p.add_argument("--machine", default="2 cores (x86_64, Linux 6.18), 24 GiB")
    p.add_argument("--write", action="store_true")
    args = p.parse_args(argv)
    by_robot = {}
    env = None
    for robot in ROBOT_TITLES:
        f = args.study / robot / "study.json"
        if not f.is_file():
            print(f"error: {f} is missing (run the study for {robot} first)", file=sys.stderr)
            return 2
        data = json.loads(f.read_text())
        by_robot[robot] = data["rows"]
        env = env or data.get("environment", {})
    versions = (f"Python {env.get('python')}, MuJoCo {env.get('mujoco')}, CasADi {env.get('casadi')} "
                f"(IPOPT {env.get('ipopt')}), Gymnasium {env.get('gymnasium')}, numpy {env.get('numpy')} "
                f"(requirements/lock.txt)")
    source = {"command": "python -m validate study --all --workers 2 (3 robots x 12 plans x 6 variants x "
                         "open_loop, pd, tvlqr, mpc)",
              "measured": f"{args.measured}, commit {args.commit}, wall time {args.wall} on 2 Ray workers",
              "machine": args.machine, "versions": versions}
    out = {f"study_matrix_{'planar' if r == 'planar_hopper' else r}.json": robot_table(r, rows, source)
           for r, rows in by_robot.items()}
    out["study_matrix_summary.json"] = summary_table(by_robot, source)
    out["study_matrix_transfer.json"] = transfer_table(by_robot, source)
    for name, table in out.items():
        text = json.dumps(table, indent=2, ensure_ascii=False) + "\n"
        if args.write:
            from assets.outputs import write_text

            write_text(ROOT / "docs" / "results" / name, text)
            print(f"wrote docs/results/{name}")
        else:
            print(name, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
