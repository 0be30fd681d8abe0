"""The MPC's C kernels against their Python / NumPy references, per robot, in one run.

    python -m benchmarks.bench_native [--robots planar_hopper,hopper3d,biped] [--repeats 7] [--json]
                                      [--table docs/results/native_kernels.json --measured TEXT]

Per robot, each timed ``--repeats`` times (median reported, with the ratio reference / C of
the same run):

* ``backward_pass_ms`` — one iLQR backward pass over 150 steps on random matrices of the
  robot's sizes (NumPy :func:`validate.controllers.ilqr_solver.backward_pass` vs
  :func:`validate.controllers.native.backward_pass_c`);
* ``rollout_us_per_step`` — the MPC's closed-loop rollout (``DirectDynamics.rollout``, 150
  steps of u = c + G x) under ``mujoco`` and under ``smooth``, Python loop vs C;
* ``jacobian_us`` — one linearisation of one env step under ``smooth`` and ``spring_damper``
  (:class:`validate.sim.Linearizer`, forward differences: the MPC's), Python loop vs
  :class:`validate.controllers.native.NativeExternal`; both give the same matrices here
  (checked in the run: ``max_abs_diff``).

States: 40 env steps from the home keyframe with zero controls (the robot on its foot),
controls 0.1 above those. With ``--json`` the last stdout line is one JSON object.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np


def _median_time(fn, repeats: int, inner: int) -> float:
    """Median over ``repeats`` of the mean time of ``inner`` calls, s."""
    fn()  # warm-up (compile, caches)
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        runs.append((time.perf_counter() - t0) / inner)
    return statistics.median(runs)


def _settled_state(env):
    from validate.sim import state

    env.reset(seed=0)
    zero = np.zeros(env.model.nu)
    for _ in range(40):
        env.step(zero)
    return state(env), env.data.ctrl.copy() + 0.1


def _pair(ref, fast, repeats, inner, scale):
    t_ref, t_fast = _median_time(ref, repeats, inner), _median_time(fast, repeats, inner)
    return {"reference": scale * t_ref, "c": scale * t_fast, "ratio": t_ref / t_fast}


def bench_robot(robot: str, repeats: int) -> dict:
    from validate.controllers.dynamics import DirectDynamics
    from validate.controllers.ilqr_solver import backward_pass
    from validate.controllers.native import backward_pass_c
    from validate.sim import Linearizer, make_env

    row: dict = {"robot": robot}
    env = make_env(robot, "mujoco")
    nx, nu, T = 2 * env.model.nv, env.model.nu, 150
    rng = np.random.default_rng(0)
    A = np.eye(nx) + 0.01 * rng.standard_normal((T, nx, nx))
    B = 0.01 * rng.standard_normal((T, nx, nu))
    X, U = rng.standard_normal((T + 1, nx)), rng.standard_normal((T, nu))
    Qk = np.repeat(np.eye(nx)[None], T, axis=0)
    lo, hi = env.model.actuator_ctrlrange.T
    args = (A, B, X, U, X + 0.01, U, Qk, np.eye(nu), np.eye(nx), X[-1], 1e-6, lo, hi)
    row["backward_pass_ms"] = _pair(lambda: backward_pass(*args), lambda: backward_pass_c(*args), repeats, 5, 1e3)

    for variant in ("mujoco", "smooth"):
        env = make_env(robot, variant)
        x, u = _settled_state(env)
        ref, fast = (DirectDynamics(env, T + 10, np.ones(nx), np.ones(nu), native=n) for n in (False, True))
        Xn, Un = np.repeat(x[None], T + 1, axis=0), np.repeat(u[None], T, axis=0)
        G, d = 0.01 * rng.standard_normal((T, nu, nx)), np.zeros((T, nu))
        row[f"rollout_us_per_step_{variant}"] = _pair(lambda: ref.rollout(x, Xn, Un, d, G, 1.0),
                                                      lambda: fast.rollout(x, Xn, Un, d, G, 1.0), repeats, 3, 1e6 / T)
        row[f"rollout_us_per_step_{variant}"]["c_code"] = bool(fast.native)

    for variant in ("smooth", "spring_damper"):
        env = make_env(robot, variant)
        x, u = _settled_state(env)
        ref, fast = Linearizer(env, centred=False), Linearizer(env, centred=False, native=True)
        entry = _pair(lambda: ref(x, u), lambda: fast(x, u), repeats, 10, 1e6)
        (A0, B0), (A1, B1) = ref(x, u), fast(x, u)
        entry["max_abs_diff"] = float(max(np.abs(A1 - A0).max(), np.abs(B1 - B0).max()))
        entry["c_code"] = fast._ext is not None
        row[f"jacobian_us_{variant}"] = entry
    return row


def _fmt(row: dict) -> str:
    parts = [row["robot"]]
    for key, v in row.items():
        if isinstance(v, dict):
            parts.append(f"{key} {v['reference']:.3g} -> {v['c']:.3g} ({v['ratio']:.1f}x)")
    return "  ".join(parts)


COLUMNS = (("backward_pass_ms", "backward pass [ms]"), ("rollout_us_per_step_mujoco", "rollout, mujoco [µs/step]"),
           ("rollout_us_per_step_smooth", "rollout, smooth [µs/step]"), ("jacobian_us_smooth", "Jacobian, smooth [µs]"),
           ("jacobian_us_spring_damper", "Jacobian, spring_damper [µs]"))


def table(rows: list[dict], repeats: int, measured: str) -> dict:
    """The results-doc table (scripts/results_doc.py) of a run: Python / NumPy → C (ratio)."""
    from assets.provenance import versions_line

    machine = f"{os.cpu_count()} cores"
    diffs = [v["max_abs_diff"] for r in rows for v in r.values() if isinstance(v, dict) and "max_abs_diff" in v]
    return {"title": "The MPC's C kernels against their Python / NumPy references (median of the repeats, same run)",
            "source": {"command": f"python -m benchmarks.bench_native --repeats {repeats}", "measured": measured,
                       "machine": machine, "versions": versions_line() + " (requirements/lock.txt)"},
            "notes": ("Cells: reference → C (reference / C). The Jacobians are one env step by forward differences "
                      f"(the MPC's); the largest entry-wise difference between the C and the Python matrices in this "
                      f"run: {max(diffs):.1g}."),
            "columns": ["robot", *(label for _, label in COLUMNS)],
            "rows": [[r["robot"], *(f"{r[k]['reference']:.3g} → {r[k]['c']:.3g} ({r[k]['ratio']:.1f}×)" for k, _ in COLUMNS)]
                     for r in rows]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_native", description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="planar_hopper,hopper3d,biped")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--table", default=None, help="also write this results-doc table (JSON)")
    parser.add_argument("--measured", default="(date, commit, load)", help="the table's source note")
    args = parser.parse_args(argv)
    from envs import ENV_IDS
    from validate.controllers.native import native_status

    robots = [r for r in args.robots.split(",") if r]
    bad = [r for r in robots if r not in ENV_IDS]
    if bad or not robots:
        print(f"error: unknown robot(s) {', '.join(bad) or '(none)'}; allowed: {', '.join(ENV_IDS)}", file=sys.stderr)
        return 2
    if args.repeats < 1:
        print(f"error: --repeats must be a positive integer, got {args.repeats}", file=sys.stderr)
        return 2
    status = native_status()
    if not status.startswith("compiled"):
        print(f"error: the C kernels are unavailable: {status}", file=sys.stderr)
        return 1
    rows = []
    for robot in robots:
        rows.append(bench_robot(robot, args.repeats))
        print(_fmt(rows[-1]), flush=True)
    if args.table:
        from pathlib import Path

        from assets.outputs import write_text

        write_text(Path(args.table), json.dumps(table(rows, args.repeats, args.measured), indent=1,
                                                ensure_ascii=False) + "\n")
    if args.json:
        print(json.dumps({"rows": rows, "repeats": args.repeats, "load_average": os.getloadavg(),
                          "native": status}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
