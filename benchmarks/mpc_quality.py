"""MPC quality on the 18 replays (3 robots × 6 simulator variants), old against new, side by side.

    python -m benchmarks.mpc_quality run --plans plans/ --label new --out results/mpc/new.json
                                         [--options '{"preset": "legacy"}'] [--robots ...] [--sim-contacts ...]
    python -m benchmarks.mpc_quality compare results/mpc/legacy.json results/mpc/new.json

``run`` replays ``<plans>/<robot>.npz`` (the task-default soft Hermite-Simpson plans, i.e.
``python -m trajopt solve --robot R --out plans/R.npz``) with the ``mpc`` controller under every
variant, **with the replay's default stop rules** (what ``python -m validate replay PLAN
--controller mpc --sim-contact V`` does), and also records, for runs that went the full horizon
or stopped for leaving the plan, what the run under the *other* rule would have given:

* ``success`` / ``final_goal_error_m`` / ``stop_reason`` / ``t_end_s``: the replay as run;
* ``full_*``: the run without the ``base_error`` stop (only falls, NaN and MuJoCo warnings stop);
* ``perturbed``: with ``--seeds K``, the same replay from K starts perturbed by
  ``--start-noise`` (default 1e-9 m, rad, m/s, rad/s: rounding level) — a success that does not
  survive a 1e-9 perturbation is chance (MPC through contact is chaotic in its inputs);
* ``cli_base_error_*``: the run truncated where the base first left the plan by 0.25 m
  (``time_to_divergence_s``), i.e. what the old CLI rule reports. (MPC is causal and
  deterministic, so the truncated full run *is* the stopped run.)

Only public replay API is used, so the script also runs against an older checkout
(``PYTHONPATH=<old checkout> python benchmarks/mpc_quality.py run ...``).
``compare`` prints one row per replay and the counts and medians.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROBOTS = ("planar_hopper", "hopper3d", "biped")
VARIANTS = ("mujoco", "mujoco_stiff", "mujoco_soft", "mujoco_elliptic", "smooth", "spring_damper")


def _one(plan, variant, options, start_noise=0.0, seed=0):
    import numpy as np

    from assets.tasks import get_task
    from validate.replay import replay

    t0 = time.perf_counter()
    # only when perturbed: an older checkout's replay has no start_noise (module docstring)
    extra = {"start_noise": start_noise, "seed": seed} if start_noise else {}
    res = replay(plan, "mpc", variant, controller_options=options, stop_on_divergence=False, **extra)
    wall = time.perf_counter() - t0
    m = res.metrics
    info = res.info.get("controller", {})
    row = {"full_success": m["success"], "full_final_goal_error_m": m["final_goal_error_m"],
           "full_stop_reason": m["stop_reason"], "full_t_end_s": m["t_end_s"],
           "time_to_divergence_s": m["time_to_divergence_s"], "wall_s": wall,
           "real_time_factor": m.get("real_time_factor"), "solves": info.get("solves"),
           "solve_time_s": info.get("solve_time_s")}
    tdiv = m["time_to_divergence_s"]
    sim = res.sim_trajectory
    if tdiv is None:
        row.update(cli_base_error_success=m["success"], cli_base_error_final_goal_error_m=m["final_goal_error_m"],
                   cli_base_error_stop_reason=m["stop_reason"], cli_base_error_t_end_s=m["t_end_s"])
    else:
        k = int(np.argmin(np.abs(sim.t - tdiv)))
        task = get_task(plan.meta["robot"])
        goal = np.asarray(plan.meta["goal"], dtype=float)
        err = float(np.linalg.norm(sim.q[k, list(task.goal_dofs)] - goal))
        row.update(cli_base_error_success=False, cli_base_error_final_goal_error_m=err,
                   cli_base_error_stop_reason="base_error", cli_base_error_t_end_s=float(sim.t[k]))
    return row


def cmd_run(args) -> int:
    from trajopt.trajectory import Trajectory

    options = json.loads(args.options) if args.options else None
    rows = []
    for robot in args.robots.split(","):
        plan = Trajectory.load(Path(args.plans) / f"{robot}.npz")
        for variant in args.sim_contacts.split(","):
            row = {"robot": robot, "sim_contact": variant, **_one(plan, variant, options)}
            # the same replay from starts perturbed by start_noise (rounding-level: outcomes that
            # flip under it are chance, not the controller)
            row["perturbed"] = [_one(plan, variant, options, args.start_noise, seed) for seed in range(1, args.seeds + 1)]
            rows.append(row)
            again = "".join("+" if r["full_success"] else "-" for r in row["perturbed"])
            print(f"{robot:14s} {variant:16s} full: ok={row['full_success']!s:5s} err={row['full_final_goal_error_m']:.3f} "
                  f"stop={row['full_stop_reason']}  base_error rule: ok={row['cli_base_error_success']!s:5s} "
                  f"err={row['cli_base_error_final_goal_error_m']:.3f}  perturbed {again or '-'}  wall {row['wall_s']:.1f} s",
                  flush=True)
    out = {"label": args.label, "options": options, "load_average": os.getloadavg(),
           "start_noise": args.start_noise, "seeds": args.seeds, "rows": rows}
    if args.out:
        from assets.outputs import write_json

        write_json(Path(args.out), out)
    print(json.dumps(out))
    return 0


def _fmt(ok, err):
    return f"{'yes' if ok else 'no ':3s} {err:7.3f}"


def cmd_compare(args) -> int:
    a, b = (json.loads(Path(p).read_text()) for p in (args.old, args.new))
    key = {(r["robot"], r["sim_contact"]): r for r in b["rows"]}
    old_rule, new_rule = args.old_rule, args.new_rule
    print(f"old = {a['label']} ({old_rule} rule), new = {b['label']} ({new_rule} rule); success, final goal error m")
    print(f"{'robot':14s} {'variant':16s} {'old':>12s} {'new':>12s}")
    olds, news = [], []
    for r in a["rows"]:
        s = key.get((r["robot"], r["sim_contact"]))
        if s is None:
            continue
        o = (r[f"{old_rule}_success"], r[f"{old_rule}_final_goal_error_m"])
        n = (s[f"{new_rule}_success"], s[f"{new_rule}_final_goal_error_m"])
        olds.append(o)
        news.append(n)
        print(f"{r['robot']:14s} {r['sim_contact']:16s} {_fmt(*o):>12s} {_fmt(*n):>12s}")
    for name, rows in (("old", olds), ("new", news)):
        print(f"{name}: {sum(ok for ok, _ in rows)}/{len(rows)} successes, median final goal error "
              f"{statistics.median(e for _, e in rows):.4f} m")
    for robot in ROBOTS:
        o = [x for r, x in zip(a["rows"], olds) if r["robot"] == robot]
        n = [s for r, s in zip(a["rows"], news) if r["robot"] == robot]
        if o:
            print(f"{robot}: old {sum(ok for ok, _ in o)}/{len(o)}, new {sum(ok for ok, _ in n)}/{len(n)}")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.mpc_quality", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--plans", default="plans")
    r.add_argument("--label", default="mpc")
    r.add_argument("--options", default=None, help="controller options, JSON")
    r.add_argument("--robots", default=",".join(ROBOTS))
    r.add_argument("--sim-contacts", default=",".join(VARIANTS))
    r.add_argument("--out", default=None)
    r.add_argument("--seeds", type=int, default=0, help="also replay from this many perturbed starts")
    r.add_argument("--start-noise", type=float, default=1e-9,
                   help="std of the start perturbation, m / rad and m/s / rad/s (default 1e-9)")
    c = sub.add_parser("compare")
    c.add_argument("old")
    c.add_argument("new")
    c.add_argument("--old-rule", default="cli_base_error", choices=("cli_base_error", "full"))
    c.add_argument("--new-rule", default="full", choices=("cli_base_error", "full"))
    args = p.parse_args(argv)
    return {"run": cmd_run, "compare": cmd_compare}[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
