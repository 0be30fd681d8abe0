"""Replay speed relative to real time per controller, and TVLQR linearisation time per plan.

    python -m benchmarks.bench_replay [--robots planar_hopper,hopper3d,biped] [--plans DIR]
                                      [--sim-contacts mujoco,smooth] [--controllers open_loop,pd,tvlqr,mpc]
                                      [--mpc-presets legacy,default] [--repeats 3] [--legacy-repeats N] [--json]

Plans: ``DIR/<robot>.npz`` when ``--plans`` is given (e.g. written by ``python -m trajopt solve
--robot R --out DIR/R.npz``), else each robot's task-default soft Hermite-Simpson plan is solved
first (``trajopt``'s Python API, not timed). For each robot, simulator variant and controller
(``mpc`` once per preset of ``--mpc-presets``, so the old and the new MPC are timed in the same
run) the plan is replayed ``--repeats`` times with ``stop_on_divergence=False`` (a run still
stops when the robot falls); reported per cell (medians over the repeats):

* ``real_time_factor`` — simulated seconds per wall-clock second of the stepping loop
  (controller + env step + recording, 2 ms steps; TVLQR gains precomputed);
* ``replay_wall_s`` — the whole ``replay`` call (env set-up, loop, metrics), gains cached;
* ``sim_s`` — simulated time of the run;
* for ``tvlqr``: ``linearization_s`` — computing the gains from scratch (cache cleared):
  one linearisation per 2 ms step plus the Riccati recursion;
* for ``mpc`` the stepping loop includes its online solves, so ``real_time_factor`` is the
  controller's own speed (below 1: slower than real time); also the per-solve percentiles and,
  for the ``direct`` dynamics, the shares of the solve time in rollouts, derivatives
  (linearisation) and the rest (backward pass, line-search bookkeeping: Python);
* ``load_before`` / ``load_after``: the 1-min load average around the cell (the machine is
  shared: compare cells of one run only).

With ``--json`` the last stdout line is one JSON object ``{"cells": [...], ...}``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time



def _plan(robot, folder):
    from validate.replay import load_plan

    if folder:
        return load_plan(os.path.join(folder, f"{robot}.npz"), robot=robot)
    from trajopt.problem import Problem
    from trajopt.solve import solve

    res = solve(Problem.for_task(robot, contact="soft"), scheme="hermite_simpson")
    if not res.success:
        raise RuntimeError(f"the {robot} plan did not solve ({res.status})")
    return res.trajectory


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_replay", description=__doc__.split("\n")[0])
    p.add_argument("--plan", default=None, help="one plan file (its robot only)")
    p.add_argument("--plans", default=None, help="folder of <robot>.npz plans (default: solve them)")
    p.add_argument("--robots", default="planar_hopper")
    p.add_argument("--sim-contacts", default="mujoco,smooth")
    p.add_argument("--controllers", default="open_loop,pd,tvlqr,mpc")
    p.add_argument("--mpc-presets", default="default", help="comma list of MPC presets to time (e.g. legacy,default)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--legacy-repeats", type=int, default=None,
                   help="repeats of the legacy MPC (default --repeats; it is the slow one)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)

    import envs
    from validate.controllers import CONTROLLERS
    from validate.controllers import gain_cache
    from validate.controllers.mpc import PRESETS
    from validate.replay import ReplayError, load_plan, replay
    from validate.sim import make_env

    variants = [v for v in args.sim_contacts.split(",") if v]
    ctrls = [c for c in args.controllers.split(",") if c]
    presets = [c for c in args.mpc_presets.split(",") if c]
    robots = [r for r in args.robots.split(",") if r]
    bad = [v for v in variants if v not in envs.SIM_CONTACTS] + [c for c in ctrls if c not in CONTROLLERS] \
        + [c for c in presets if c not in PRESETS] + [r for r in robots if r not in envs.ENV_IDS]
    if bad or args.repeats < 1:
        print(f"error: unknown names {bad} or --repeats < 1; variants: {', '.join(envs.SIM_CONTACTS)}; "
              f"controllers: {', '.join(CONTROLLERS)}; presets: {', '.join(PRESETS)}", file=sys.stderr)
        return 2
    plans = {}
    try:
        if args.plan:
            plan = load_plan(args.plan)
            plans[plan.meta["robot"]] = plan
        else:
            for robot in robots:
                plans[robot] = _plan(robot, args.plans)
    except ReplayError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cells = []
    for robot, plan in plans.items():
        for variant in variants:
            env = make_env(robot, variant, goal=plan.meta.get("goal"))
            runs = [(c, None) for c in ctrls if c != "mpc"] + ([("mpc", pr) for pr in presets] if "mpc" in ctrls else [])
            for ctrl, preset in runs:
                opts = None if preset is None else {"preset": preset}
                cell = {"robot": robot, "sim_contact": variant, "controller": ctrl, "preset": preset,
                        "load_before": os.getloadavg()[0]}
                if ctrl == "tvlqr":
                    lin = []
                    for _ in range(args.repeats):
                        gain_cache.clear_cache()
                        r = replay(plan, ctrl, variant, env=env, stop_on_divergence=False)
                        lin.append(r.metrics["prepare_time_s"])
                    cell["linearization_s"] = statistics.median(lin)
                    cell["linearization_per_step_ms"] = 1e3 * cell["linearization_s"] / max(1, int(plan.duration / env.dt))
                rtf, wall, sim, infos = [], [], [], []
                reps = args.legacy_repeats if preset == "legacy" and args.legacy_repeats else args.repeats
                cell["repeats"] = reps
                for _ in range(reps):
                    t0 = time.perf_counter()
                    r = replay(plan, ctrl, variant, env=env, stop_on_divergence=False, controller_options=opts)
                    wall.append(time.perf_counter() - t0)
                    rtf.append(r.metrics["real_time_factor"])
                    sim.append(r.metrics["sim_time_s"])
                    infos.append(r.info["controller"])
                cell.update(real_time_factor=statistics.median(rtf), replay_wall_s=statistics.median(wall),
                            sim_s=statistics.median(sim), steps=int(round(statistics.median(sim) / env.dt)),
                            load_after=os.getloadavg()[0])
                if ctrl == "mpc":
                    i = rtf.index(statistics.median_low(rtf))
                    info = infos[i]
                    cell.update({k: info.get(k) for k in ("solves", "solve_time_s", "solve_time_p50_ms",
                                                           "solve_time_p90_ms", "solve_time_max_ms", "rollout_s",
                                                           "linearize_s", "other_s", "linearized_steps",
                                                           "reused_linearizations", "rollout_steps")})
                cells.append(cell)
                if not args.json:
                    name = ctrl if preset is None else f"mpc:{preset}"
                    extra = (f"  linearisation {cell['linearization_s']:.2f} s "
                             f"({cell['linearization_per_step_ms']:.2f} ms/step)") if "linearization_s" in cell else ""
                    if cell.get("rollout_s") is not None and cell.get("solve_time_s"):
                        st = cell["solve_time_s"]
                        extra += (f"  solve shares: rollouts {cell['rollout_s'] / st:.0%}, derivatives "
                                  f"{cell['linearize_s'] / st:.0%}, other {cell['other_s'] / st:.0%}")
                    print(f"{robot:14s} {variant:16s} {name:12s} {cell['real_time_factor']:7.2f}x real time over "
                          f"{cell['sim_s']:.2f} s simulated, replay {cell['replay_wall_s']:.2f} s{extra} "
                          f"(load {cell['load_before']:.2f}→{cell['load_after']:.2f})", flush=True)
            mp = [c for c in cells if c["robot"] == robot and c["sim_contact"] == variant and c["controller"] == "mpc"]
            old = next((c for c in mp if c["preset"] == "legacy"), None)
            for c in mp:
                if old is not None and c is not old:
                    c["ratio_vs_legacy"] = c["real_time_factor"] / old["real_time_factor"]
                    if not args.json:
                        print(f"{robot:14s} {variant:16s} mpc:{c['preset']} / mpc:legacy = {c['ratio_vs_legacy']:.1f}x",
                              flush=True)
    if args.json:
        print(json.dumps({"plans": args.plans or args.plan or "solved", "repeats": args.repeats, "cells": cells}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
