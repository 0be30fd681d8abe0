"""Replay speed relative to real time per controller, and TVLQR linearisation time per plan.

    python -m benchmarks.bench_replay [--plan PLAN.npz] [--sim-contacts mujoco,smooth]
                                      [--repeats 5] [--json]

Without ``--plan`` the planar hopper's default soft Hermite-Simpson plan is solved first
(``trajopt``'s Python API, not timed). For each simulator variant and controller the plan is
replayed ``--repeats`` times with ``stop_on_divergence=False`` (a run still stops when the robot
falls); reported per cell (medians over the repeats):

* ``real_time_factor`` — simulated seconds per wall-clock second of the stepping loop
  (controller + env step + recording, 2 ms steps; TVLQR gains precomputed);
* ``replay_wall_s`` — the whole ``replay`` call (env set-up, loop, metrics), gains cached;
* ``sim_s`` — simulated time of the run;
* for ``tvlqr``: ``linearization_s`` — computing the gains from scratch (cache cleared):
  one linearisation per 2 ms step (``mjd_transitionFD`` or the own FD of the external
  variants) plus the Riccati recursion, median of ``--repeats`` runs;
* for ``mpc`` the stepping loop includes its online solves (a 0.3-s iLQR every 10 ms), so
  ``real_time_factor`` is the controller's own speed (below 1: slower than real time).

With ``--json`` the last stdout line is one JSON object ``{"plan": ..., "cells": [...]}``.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_replay", description=__doc__.split("\n")[0])
    p.add_argument("--plan", default=None, help="plan file (default: solve the planar hopper, soft, Hermite-Simpson)")
    p.add_argument("--sim-contacts", default="mujoco,smooth")
    p.add_argument("--controllers", default="open_loop,pd,tvlqr,mpc")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)

    import envs
    from validate.controllers import CONTROLLERS
    from validate.controllers import tvlqr as tv
    from validate.replay import ReplayError, load_plan, replay
    from validate.sim import make_env

    variants = [v for v in args.sim_contacts.split(",") if v]
    ctrls = [c for c in args.controllers.split(",") if c]
    bad = [v for v in variants if v not in envs.SIM_CONTACTS] + [c for c in ctrls if c not in CONTROLLERS]
    if bad or args.repeats < 1:
        print(f"error: unknown names {bad} or --repeats < 1; variants: {', '.join(envs.SIM_CONTACTS)}; "
              f"controllers: {', '.join(CONTROLLERS)}", file=sys.stderr)
        return 2
    if args.plan:
        try:
            plan = load_plan(args.plan)
        except ReplayError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        name = args.plan
    else:
        from trajopt.problem import Problem
        from trajopt.solve import solve

        res = solve(Problem.for_task("planar_hopper", contact="soft"), scheme="hermite_simpson")
        if not res.success:
            print(f"error: the plan did not solve ({res.status})", file=sys.stderr)
            return 1
        plan, name = res.trajectory, "planar_hopper soft/hermite_simpson (solved)"
    robot = plan.meta["robot"]
    cells = []
    for variant in variants:
        env = make_env(robot, variant, goal=plan.meta.get("goal"))
        for ctrl in ctrls:
            cell = {"sim_contact": variant, "controller": ctrl}
            if ctrl == "tvlqr":
                lin = []
                for _ in range(args.repeats):
                    tv.clear_cache()
                    r = replay(plan, ctrl, variant, env=env, stop_on_divergence=False)
                    lin.append(r.metrics["prepare_time_s"])
                cell["linearization_s"] = statistics.median(lin)
                cell["linearization_per_step_ms"] = 1e3 * cell["linearization_s"] / max(1, int(plan.duration / env.dt))
            rtf, wall, sim = [], [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                r = replay(plan, ctrl, variant, env=env, stop_on_divergence=False)
                wall.append(time.perf_counter() - t0)
                rtf.append(r.metrics["real_time_factor"])
                sim.append(r.metrics["sim_time_s"])
            cell.update(real_time_factor=statistics.median(rtf), replay_wall_s=statistics.median(wall),
                        sim_s=statistics.median(sim), steps=int(round(statistics.median(sim) / env.dt)))
            cells.append(cell)
            if not args.json:
                extra = (f"  linearisation {cell['linearization_s']:.2f} s "
                         f"({cell['linearization_per_step_ms']:.2f} ms/step)") if "linearization_s" in cell else ""
                print(f"{variant:16s} {ctrl:9s} {cell['real_time_factor']:7.1f}x real time over "
                      f"{cell['sim_s']:.2f} s simulated, replay {cell['replay_wall_s']:.2f} s{extra}", flush=True)
    if args.json:
        print(json.dumps({"plan": name, "repeats": args.repeats, "cells": cells}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
