"""``python -m validate demo``: the project's main job in one command.

Solves the planar hopper's ``hop_forward`` with soft contact and Hermite-Simpson twice — at the
task's default node count and with ``--nodes 180`` (``python -m trajopt solve``) — replays each
plan open loop and with TVLQR under the ``mujoco`` and the ``smooth`` (matched) simulator
variants, prints the table and writes under
``<out>/demo/``: the plans, ``demo.csv``, ``demo.md``, one figure per variant for the fine plan
(``replay_<variant>.png``: planned vs simulated base path and contact forces) and two videos
(``tvlqr_mujoco.mp4``, ``tvlqr_smooth.mp4``).

Why also 180 nodes (h = 11 ms, a 20–40 s solve) and not only the task's 60 (h = 34 ms): at 60 the
transcription error alone (the leg's series spring, k_l/m = 3000/0.8 s⁻², has ω·h ≈ 2) makes every
replay diverge, even in the matched model with TVLQR (the study shows it); at 180 the matched
case reaches the goal and the comparison isolates the contact model.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from validate.study import CSV_FIELDS, _row_from_metrics, get_plan, markdown

ROBOT, CONTACT, SCHEME, NODES = "planar_hopper", "soft", "hermite_simpson", 180
VARIANTS = ("mujoco", "smooth")
CONTROLLERS = ("open_loop", "tvlqr")


def run_demo(out: Path, video: bool = True, as_json: bool = False) -> int:
    from validate.io import write_csv, write_text
    from validate.plots import plot_cell
    from validate.replay import interval_defects, replay

    folder = out / "demo"
    folder.mkdir(parents=True, exist_ok=True)
    log = (lambda *a, **k: print(*a, file=sys.stderr, **k)) if as_json else print
    rows, written, keep = [], {}, {}
    # the task's default resolution first (for the table), then the fine plan (figures, videos)
    for nodes in (None, NODES):
        label = "task default" if nodes is None else str(nodes)
        log(f"solving {ROBOT} ({CONTACT}, {SCHEME}, nodes: {label}) ...", flush=True)
        plan, sinfo = get_plan(folder, ROBOT, CONTACT, SCHEME, log=log, nodes=nodes)
        if plan is None:
            print(f"error: the solve failed ({sinfo.get('solve_status')}); nothing replayed", file=sys.stderr)
            return 1
        log(f"plan: {sinfo['plan_file']} ({sinfo['solve_status']}, {plan.N} nodes)")
        written[f"plan_N{plan.N}"] = sinfo["plan_file"]
        base = {"robot": ROBOT, "plan_id": f"{CONTACT}/{SCHEME}/N={plan.N}", "plan_contact": CONTACT,
                "plan_scheme": SCHEME, "plan_cost": plan.meta.get("cost"),
                "plan_goal_error_m": plan.meta.get("goal_error_m"), **sinfo}
        for variant in VARIANTS:
            sims = {}
            defects = interval_defects(plan, variant)
            for ctrl in CONTROLLERS:
                res = replay(plan, ctrl, variant, plan_name=sinfo["plan_file"])
                rows.append({**_row_from_metrics(base, res.metrics), **defects})
                sims[ctrl] = res.sim_trajectory
                if ctrl == "tvlqr" and nodes is not None:
                    keep[variant] = res.sim_trajectory
            if nodes is not None:
                fig = folder / f"replay_{variant}.png"
                plot_cell(plan, sims, fig, title=f"{ROBOT}: soft Hermite-Simpson plan (N={plan.N}) "
                                                 f"simulated under {variant}")
                written[f"plot_{variant}"] = str(fig)
    write_csv(folder / "demo.csv", rows, CSV_FIELDS)
    md = markdown(ROBOT, rows)
    write_text(folder / "demo.md", md)
    written.update(csv=str(folder / "demo.csv"), markdown=str(folder / "demo.md"))
    if video:
        from validate.video import VideoError, write_video

        for variant, sim in keep.items():
            try:
                written[f"video_{variant}"] = str(write_video(sim, folder / f"tvlqr_{variant}.mp4"))
            except VideoError as exc:
                log(f"warning: no video ({exc})")
                break
    if as_json:
        print(json.dumps({"rows": [{k: r.get(k) for k in ("plan_id", "controller", "sim_contact", "success",
                                                          "final_goal_error_m", "base_rmse_m",
                                                          "time_to_divergence_s")} for r in rows], **written}))
    else:
        print(md.split("## all replays")[0])
        for k, v in written.items():
            print(f"{k:12s} {v}")
    return 0
