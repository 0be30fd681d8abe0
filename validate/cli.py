"""Command line of the validation part (docs/ARCHITECTURE.md, "Command line").

    python -m validate replay PLAN.npz [--controller tvlqr] [--sim-contact mujoco] [--stop-rule controller]
                                       [--realtime] [--mpc-preset default] [--plot F.png] [--video F.mp4]
                                       [--save-sim F.npz] [--json]
    python -m validate study --robot R [--out results/study] [--all] [--quick] [--workers N]
                             [--address auto|ray://HOST:PORT] [--json]
    python -m validate demo [--out results/] [--json]
    python -m validate report RESULTS [--out RESULTS/report] [--json]
    python -m validate rl train|eval|compare ...          (validate.rl.cli)

Exit codes: 0 done, 1 the run failed (e.g. a solve in ``demo``, a video that cannot be
encoded), 2 bad input (unknown name, missing/corrupt plan, a plan for another robot,
unwritable output): one line on stderr, no traceback, nothing written; 130 interrupted (the
finished files are named). A replay that does not reach the goal is a result, not a failure:
exit 0 with ``"success": false``. ``--json``: one JSON object on the last line of stdout.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from assets.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE, UsageError, integer_in, kept, name_list, output_file, output_folder
from assets.cli import Parser as _Parser
from assets.cli import positive as _positive
from assets.cli import run as _run


def build_parser() -> argparse.ArgumentParser:
    import envs
    from trajopt.contact import CONTACT_MODELS
    from trajopt.schemes import SCHEMES
    from validate.controllers import CONTROLLERS

    p = _Parser(prog="python -m validate", description="Replay plans in MuJoCo and measure the mismatch.")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    r = sub.add_parser("replay", help="replay one plan under one controller and simulator variant")
    r.add_argument("plan", help="plan file (.npz) written by python -m trajopt solve")
    r.add_argument("--controller", default="open_loop", choices=list(CONTROLLERS))
    r.add_argument("--sim-contact", default="mujoco", choices=list(envs.SIM_CONTACTS))
    r.add_argument("--robot", default=None, choices=list(envs.ENV_IDS), help="fail unless the plan is for this robot")
    r.add_argument("--divergence-threshold", type=_positive, default=None, help="base error that counts as divergence, m (0.25)")
    r.add_argument("--stop-rule", default="controller", choices=("controller", "base_error", "fall"),
                   help="when the run stops early: the controller's own rule (default: trackers that follow the "
                        "plan at the divergence threshold, mpc only when it falls), or force base_error / fall")
    r.add_argument("--realtime", action="store_true",
                   help="mpc only: a wall-clock budget of one re-plan period per solve, late solutions applied late")
    r.add_argument("--mpc-preset", default=None, metavar="NAME",
                   help="mpc only: the settings preset (validate/controllers/mpc.py PRESETS; default: default)")
    r.add_argument("--plot", default=None, help="write planned vs simulated base path and contact forces (PNG)")
    r.add_argument("--video", default=None, help="write an mp4 of the replay (MUJOCO_GL=egl)")
    r.add_argument("--save-sim", default=None, help="write the simulated trajectory (.npz)")
    r.add_argument("--json", action="store_true", help="one JSON object on the last line of stdout")

    s = sub.add_parser("study", help="every plan model × scheme under every variant × controller")
    g = s.add_mutually_exclusive_group(required=True)
    g.add_argument("--robot", choices=list(envs.ENV_IDS))
    g.add_argument("--all", action="store_true", help="all three robots")
    s.add_argument("--out", default="results/study",
                   help="study folder: results.sqlite, artefacts/, <robot>/study.{csv,md} (default results/study)")
    s.add_argument("--quick", action="store_true", help="only the soft Hermite-Simpson plan")
    s.add_argument("--task", default=None, help="a task of the robot(s) instead of the default "
                                                "(e.g. step_up, hop_around; outputs in <out>/<robot>-<task>/)")
    s.add_argument("--contacts", type=name_list(CONTACT_MODELS, "contact model"), default=None, metavar="A,B",
                   help="planning contact models (default: all three)")
    s.add_argument("--schemes", type=name_list(SCHEMES, "scheme"), default=None, metavar="A,B",
                   help="transcription schemes (default: all four)")
    s.add_argument("--workers", type=integer_in(1, 1024), default=None,
                   help="CPUs of the local Ray (default: the machine's cores)")
    s.add_argument("--address", default=None, help="join a Ray cluster: auto or ray://HOST:PORT")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--controllers", type=name_list(CONTROLLERS, "controller"), default=None, metavar="A,B",
                   help="comma list (default: open_loop,pd,tvlqr,mpc)")
    s.add_argument("--sim-contacts", type=name_list(envs.SIM_CONTACTS, "sim contact"), default=None, metavar="A,B",
                   help="comma list (default: all six)")
    s.add_argument("--no-plots", action="store_true")
    s.add_argument("--solve-timeout", type=_positive, default=None, help="seconds per solve (900)")
    s.add_argument("--json", action="store_true")

    d = sub.add_parser("demo", help="solve the planar hopper, replay open loop, with TVLQR and with MPC, plots + videos")
    d.add_argument("--out", default="results", help="output folder (default results/)")
    d.add_argument("--no-video", action="store_true")
    d.add_argument("--json", action="store_true")

    rp = sub.add_parser("report", help="a study's database as a static web site (opens from the file system)")
    rp.add_argument("results", help="study folder (holds results.sqlite), e.g. results/demo")
    rp.add_argument("--out", default=None, help="site folder (default RESULTS/report)")
    rp.add_argument("--json", action="store_true")
    return p


# --------------------------------------------------------------------------- replay
def _check_out(path: str | None, suffix: str, flag: str) -> Path | None:
    return None if path is None else output_file(flag, suffix)(path)


def cmd_replay(args) -> int:
    from validate import metrics as M
    from validate.replay import load_plan, replay

    plot = _check_out(args.plot, ".png", "--plot")
    video = _check_out(args.video, ".mp4", "--video")
    save = _check_out(args.save_sim, ".npz", "--save-sim")
    if args.realtime and args.controller != "mpc":
        raise UsageError(f"--realtime applies to the mpc controller only, not {args.controller!r}")
    options = {}
    if args.mpc_preset is not None:  # an unknown name is refused by mpc_settings, through replay
        if args.controller != "mpc":
            raise UsageError(f"--mpc-preset applies to the mpc controller only, not {args.controller!r}")
        options["preset"] = args.mpc_preset
    if args.realtime:
        options["realtime"] = True
    plan = load_plan(args.plan, robot=args.robot)
    stop = {"controller": None, "base_error": True, "fall": False}[args.stop_rule]
    res = replay(plan, args.controller, args.sim_contact, plan_name=str(args.plan),
                 controller_options=options or None, stop_on_divergence=stop,
                 divergence_threshold_m=args.divergence_threshold or M.DIVERGENCE_THRESHOLD_M)
    m = res.metrics
    written = {}
    if plot is not None:
        from validate.plots import plot_cell

        plot_cell(plan, {args.controller: res.sim_trajectory}, plot,
                  title=f"{plan.meta['robot']}: {Path(args.plan).name} ({args.controller}, {args.sim_contact})")
        written["plot"] = kept(plot)
    if video is not None:
        from validate.video import VideoError, write_video

        try:
            write_video(res.sim_trajectory, video)
        except VideoError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_FAILED
        written["video"] = kept(video)
    if save is not None:
        written["sim"] = kept(res.sim_trajectory.save(save))
    out = {k: m[k] for k in M.JSON_KEYS}
    if args.json:
        extra = {k: m[k] for k in ("stop_reason", "t_end_s", "touchdowns_sim_s", "touchdowns_plan_s",
                                   "touchdown_error_s", "flight_com_drift_m", "plan_flight_com_drift_m",
                                   "prepare_time_s", "real_time_factor", "stop_rule", "solve_time_p50_ms",
                                   "solve_time_p90_ms", "solve_time_max_ms", "deadline_misses")}
        extra.update({k: m[k] for k in ("mpc_preset", "mpc_horizon_s") if k in m})
        print(json.dumps({**out, **extra, **written, "environment": m["environment"]}))
    else:
        for k, v in out.items():
            print(f"{k:22s} {v}")
        print(f"{'stop_reason':22s} {m['stop_reason']}  (t_end {m['t_end_s']:.3f} s, rule {m['stop_rule']})")
        if m.get("solve_time_p50_ms") is not None:
            print(f"{'real_time_factor':22s} {m['real_time_factor']:.2f}  (solve p50/p90/max "
                  f"{m['solve_time_p50_ms']:.1f}/{m['solve_time_p90_ms']:.1f}/{m['solve_time_max_ms']:.1f} ms"
                  + (f", {m['deadline_misses']} deadline misses" if m.get("deadline_misses") is not None else "") + ")")
        for k, v in written.items():
            print(f"{k:22s} {v}")
    return EXIT_OK


# --------------------------------------------------------------------------- study
def cmd_study(args) -> int:
    import envs
    from validate.study import SOLVE_TIMEOUT_S, run_study

    robots = list(envs.ENV_IDS) if args.all else [args.robot]
    if args.task is not None:  # checked before anything is written
        from assets.tasks import get_task

        for robot in robots:
            try:
                get_task(robot, args.task)
            except ValueError as exc:
                raise UsageError(str(exc)) from None
    out = output_folder(args.out)
    contacts, schemes = (["soft"], ["hermite_simpson"]) if args.quick else (args.contacts, args.schemes)
    quiet = args.json or not args.no_progress
    log = (lambda *a, **k: None) if quiet else print
    summary = run_study(robots, out, contacts=contacts, schemes=schemes, sim_contacts=args.sim_contacts,
                        controllers=args.controllers, plots=not args.no_plots,
                        timeout=args.solve_timeout or SOLVE_TIMEOUT_S, workers=args.workers, address=args.address,
                        progress=not args.no_progress, log=log, task=args.task)
    kept(summary["_run"]["database"])
    if args.json:
        print(json.dumps(summary, default=str))
    else:
        for robot in robots:
            print(Path(summary[robot]["markdown"]).read_text().split("## all replays")[0])
        run = summary["_run"]
        print(f"database {run['database']}: {run['solved']} solved, {run['replayed']} replayed, "
              f"{run['reused_solves']} + {run['reused_replays']} reused, {run['failed']} failed")
    failed = sum(len(summary[r]["failed_solves"]) + summary[r]["failed_replays"] for r in robots)
    return EXIT_OK if failed == 0 else EXIT_FAILED


# --------------------------------------------------------------------------- demo
def cmd_demo(args) -> int:
    from validate.demo import run_demo

    output_folder(Path(args.out) / "demo")
    return run_demo(Path(args.out), video=not args.no_video, as_json=args.json)


# --------------------------------------------------------------------------- report
def cmd_report(args) -> int:
    from validate.report import build_report
    from validate.results_db import ResultsDB

    ResultsDB.read_only(args.results).close()  # bad input before anything is written
    out = output_folder(args.out if args.out is not None else Path(args.results) / "report")
    summary = build_report(args.results, out, log=lambda *a: print(*a, file=sys.stderr))
    kept(summary["index"])
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"report: {summary['pages']} pages, {summary['media']} media files, "
              f"{summary['bytes'] / 1e6:.1f} MB in {summary['build_time_s']:.1f} s")
        print(f"open {Path(summary['index']).resolve()}")
    return EXIT_OK


def _rl(argv: list[str]) -> int:
    try:
        from validate.rl.cli import main as rl_main
    except ImportError as exc:
        print(f"error: the RL part is not available ({exc})", file=sys.stderr)
        return EXIT_USAGE
    return rl_main(argv)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["rl"]:
        return _rl(argv[1:])
    return _run(build_parser(), {"replay": cmd_replay, "study": cmd_study, "demo": cmd_demo, "report": cmd_report,
                                      "rl": None}, argv)
