"""``python -m validate demo``: the project's main job in one command.

Solves the planar hopper's ``hop_forward`` with soft contact and Hermite-Simpson
(``python -m trajopt solve``, its defaults), replays the plan open loop and with TVLQR under the
``mujoco`` and the ``smooth`` (matched) simulator variants, prints the table and writes under
``<out>/demo/``: the plan, ``demo.csv``, ``demo.md``, one figure per variant
(``replay_<variant>.png``: planned vs simulated base path and contact forces) and one video
(``tvlqr_mujoco.mp4``).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from validate.study import CSV_FIELDS, _row_from_metrics, get_plan, markdown

ROBOT, CONTACT, SCHEME = "planar_hopper", "soft", "hermite_simpson"
VARIANTS = ("mujoco", "smooth")
CONTROLLERS = ("open_loop", "tvlqr")


def run_demo(out: Path, video: bool = True, as_json: bool = False) -> int:
    from validate.io import write_csv, write_text
    from validate.plots import plot_cell
    from validate.replay import replay

    folder = out / "demo"
    folder.mkdir(parents=True, exist_ok=True)
    log = (lambda *a, **k: print(*a, file=sys.stderr, **k)) if as_json else print
    log(f"solving {ROBOT} ({CONTACT}, {SCHEME}) ...", flush=True)
    plan, sinfo = get_plan(folder, ROBOT, CONTACT, SCHEME, log=log)
    if plan is None:
        print(f"error: the solve failed ({sinfo.get('solve_status')}); nothing replayed", file=sys.stderr)
        return 1
    log(f"plan: {sinfo['plan_file']} ({sinfo['solve_status']})")
    base = {"robot": ROBOT, "plan_id": f"{CONTACT}/{SCHEME}", "plan_contact": CONTACT, "plan_scheme": SCHEME,
            "plan_cost": plan.meta.get("cost"), "plan_goal_error_m": plan.meta.get("goal_error_m"), **sinfo}
    rows, written = [], {"plan": sinfo["plan_file"]}
    keep = None
    for variant in VARIANTS:
        sims = {}
        for ctrl in CONTROLLERS:
            res = replay(plan, ctrl, variant, plan_name=sinfo["plan_file"])
            rows.append(_row_from_metrics(base, res.metrics))
            sims[ctrl] = res.sim_trajectory
            if ctrl == "tvlqr" and variant == "mujoco":
                keep = res.sim_trajectory
        fig = folder / f"replay_{variant}.png"
        plot_cell(plan, sims, fig, title=f"{ROBOT}: soft Hermite-Simpson plan simulated under {variant}")
        written[f"plot_{variant}"] = str(fig)
    write_csv(folder / "demo.csv", rows, CSV_FIELDS)
    md = markdown(ROBOT, rows)
    write_text(folder / "demo.md", md)
    written.update(csv=str(folder / "demo.csv"), markdown=str(folder / "demo.md"))
    if video and keep is not None:
        from validate.video import VideoError, write_video

        try:
            written["video"] = str(write_video(keep, folder / "tvlqr_mujoco.mp4"))
        except VideoError as exc:
            log(f"warning: no video ({exc})")
    if as_json:
        print(json.dumps({"rows": [{k: r.get(k) for k in ("controller", "sim_contact", "success",
                                                          "final_goal_error_m", "base_rmse_m",
                                                          "time_to_divergence_s")} for r in rows], **written}))
    else:
        print(md.split("## all replays")[0])
        for k, v in written.items():
            print(f"{k:12s} {v}")
    return 0
