"""Env step throughput against raw ``mj_step × frame_skip`` on the same model.

    python -m benchmarks.bench_env [--robots planar_hopper,biped] [--steps 3000] [--repeats 7]
                                   [--sim-contact mujoco] [--json]

For each robot: one unwrapped env (``gymnasium.make(id).unwrapped``) is reset with a fixed
seed; ``--steps`` random actions (fixed seed, uniform in the action space) are played as
episodes of ``--episode`` steps, each starting again from that reset state (copied MjData, so
a robot that falls never runs for long: an episode of 100 steps is 1 s, about when the random
hoppers have fallen). The raw loop plays the same actions from the same states on the same
``MjModel`` object with ``data.ctrl[:] = a; mj_step(m, d, frame_skip)``: both integrate the
identical trajectories (same contacts). Only the steps are timed (not the state copies).
Each measurement is repeated ``--repeats`` times, env and raw interleaved episode by episode; the median time per
step is reported and ``ratio`` = median over the repeats of env / raw (goal ≤ 1.25), and
``ratio_min`` = fastest env repeat / fastest raw repeat (robust to other load). The env returned by
``gymnasium.make`` (TimeLimit + OrderEnforcing wrappers, passive checker off) is timed too.

The last stdout line with ``--json`` is one JSON object ``{"robots": {robot: {...}}}``.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import mujoco
import numpy as np


def _time_episode_env(step, data, model, start, actions) -> float:
    mujoco.mj_copyData(data, model, start)
    t0 = time.perf_counter()
    for a in actions:
        step(a)
    return time.perf_counter() - t0


def _time_episode_raw(model, data, start, actions, nstep) -> float:
    mujoco.mj_copyData(data, model, start)
    ctrl = data.ctrl
    mj_step = mujoco.mj_step
    t0 = time.perf_counter()
    for a in actions:
        ctrl[:] = a
        mj_step(model, data, nstep)
    return time.perf_counter() - t0


def bench_robot(robot: str, steps: int, repeats: int, sim_contact: str = "mujoco",
                episode: int = 100) -> dict:
    import gymnasium as gym

    import envs

    env_id = envs.ENV_IDS[robot]
    wrapped = gym.make(env_id, sim_contact=sim_contact, disable_env_checker=True)
    env = wrapped.unwrapped
    rng = np.random.default_rng(0)
    lo, hi = env.action_space.low, env.action_space.high
    actions = [rng.uniform(lo, hi).astype(np.float32) for _ in range(steps)]
    nstep = env.frame_skip * env.substeps

    wrapped.reset(seed=0)
    start = mujoco.MjData(env.model)
    mujoco.mj_copyData(start, env.model, env.data)
    raw_data = mujoco.MjData(env.model)

    episodes = [actions[i:i + episode] for i in range(0, steps, episode)]
    t_env, t_raw, t_wrapped = [], [], []
    for _ in range(repeats):
        # interleaved episode by episode, so that load changes hit env and raw alike
        te = tr = tw = 0.0
        for actions in episodes:
            te += _time_episode_env(env.step, env.data, env.model, start, actions)
            tr += _time_episode_raw(env.model, raw_data, start, actions, nstep)
            wrapped.reset(seed=0)  # TimeLimit's step counter; then the same start state
            tw += _time_episode_env(wrapped.step, env.data, env.model, start, actions)
        t_env.append(te / steps)
        t_raw.append(tr / steps)
        t_wrapped.append(tw / steps)
    same = bool(np.array_equal(env.data.qpos, raw_data.qpos))
    wrapped.close()
    env_s, raw_s, wr_s = (statistics.median(t) for t in (t_env, t_raw, t_wrapped))
    return {
        "sim_contact": sim_contact,
        "frame_skip": env.frame_skip,
        "physics_steps_per_env_step": nstep,
        "env_us_per_step": env_s * 1e6,
        "raw_us_per_step": raw_s * 1e6,
        "wrapped_env_us_per_step": wr_s * 1e6,
        "ratio": statistics.median(e / r for e, r in zip(t_env, t_raw)),
        "ratio_wrapped": statistics.median(w / r for w, r in zip(t_wrapped, t_raw)),
        # best-of-repeats ratio: the least disturbed by other load on the machine
        "ratio_min": min(t_env) / min(t_raw),
        "env_steps_per_s": 1.0 / env_s,
        "episode_steps": episode,
        "same_final_state": same,
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_env", description=__doc__.split("\n")[0])
    p.add_argument("--robots", default="planar_hopper,hopper3d,biped")
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--episode", type=int, default=100)
    p.add_argument("--sim-contact", default="mujoco")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    import envs

    robots = [r for r in args.robots.split(",") if r]
    bad = [r for r in robots if r not in envs.ENV_IDS]
    if bad or args.sim_contact not in envs.SIM_CONTACTS or min(args.steps, args.repeats, args.episode) < 1:
        print(f"error: robots must be among {', '.join(envs.ENV_IDS)}, sim-contact among "
              f"{', '.join(envs.SIM_CONTACTS)}, steps, repeats, episode >= 1", file=sys.stderr)
        return 2
    out = {}
    for r in robots:
        res = bench_robot(r, args.steps, args.repeats, args.sim_contact, args.episode)
        out[r] = res
        print(f"{r:14s} {args.sim_contact}: env {res['env_us_per_step']:7.1f} us/step, raw mj_step x "
              f"{res['physics_steps_per_env_step']} {res['raw_us_per_step']:7.1f} us, ratio "
              f"{res['ratio']:.3f} (best-of-{args.repeats} {res['ratio_min']:.3f}; gym.make-wrapped "
              f"{res['ratio_wrapped']:.3f})")
    if args.json:
        print(json.dumps({"robots": out, "goal_ratio": 1.25}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
