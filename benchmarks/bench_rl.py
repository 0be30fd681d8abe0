"""PPO and SAC training throughput here: environment steps per second of ``model.learn``.

    python -m benchmarks.bench_rl [--robots planar_hopper] [--algos ppo,sac] [--ppo-steps 16384]
                                  [--sac-steps 1000] [--repeats 3] [--json]

Each measurement builds the training set-up of ``validate.rl.train`` (same wrappers,
VecNormalize, hyperparameters of ``validate.rl.hyperparams`` — PPO 16 envs × 256 steps, batch
512, 10 epochs, action repeat 4; SAC batch 256, one gradient step per decision, [256, 256],
action repeat 4) and times ``learn`` for the given number of agent steps (decisions);
reported are env steps/s (decisions × action repeat; one env step = 0.01 s simulated) and
decisions/s; SAC is timed in its learning phase (``learning_starts`` is
reached before the clock starts: a warm-up ``learn`` of ``learning_starts`` steps with
``learning_starts`` = 256). One torch thread (as in training). The median over ``--repeats``
runs is reported, with the spread (min, max). The machine is shared: the numbers are what
this machine gave at the time, not a property of the code alone.

With ``--json`` the last stdout line is one JSON object
``{"robots": {robot: {algo: {"steps_per_s": median env steps/s, "agent_steps_per_s": ..,
"min": .., "max": .., "runs": [...]}}}}``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time


def _build(robot: str, algo: str, seed: int):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from validate.rl.hyperparams import hyperparams
    from validate.rl.algos import algo_class, algo_settings
    from validate.rl.wrappers import make_training_env

    hp, env_cfg = hyperparams(algo, robot)
    hp.pop("n_timesteps")
    n = hp.pop("n_envs")
    if algo == "sac":
        hp["learning_starts"] = 256
    venv = make_vec_env(lambda: make_training_env(robot, train=True, max_episode_steps=env_cfg["max_episode_steps"],
                                         action_repeat=env_cfg["action_repeat"],
                                         goal_range=env_cfg["goal_range"],
                                         respawn_on_fall=env_cfg["respawn_on_fall"]),
                        n_envs=n, seed=seed, vec_env_cls=DummyVecEnv)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=False, gamma=hp.get("gamma", 0.99))
    kwargs, pk = algo_settings(hp)
    return algo_class(algo)("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, policy_kwargs=pk, **kwargs)


def measure(robot: str, algo: str, steps: int, seed: int = 0) -> tuple[float, float]:
    """(agent steps/s, env steps/s) of one ``learn(steps)`` (SAC: after its warm-up); env steps =
    agent steps × the action repeat of the settings."""
    from validate.rl.hyperparams import hyperparams

    repeat = hyperparams(algo, robot)[1]["action_repeat"]
    model = _build(robot, algo, seed)
    if algo == "sac":
        model.learn(model.learning_starts + 1)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - t0)
    return rate, rate * repeat


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.bench_rl", description=__doc__.splitlines()[0])
    p.add_argument("--robots", default="planar_hopper")
    p.add_argument("--algos", default="ppo,sac")
    p.add_argument("--ppo-steps", type=int, default=16384)
    p.add_argument("--sac-steps", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    import assets

    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    algos = [a.strip() for a in args.algos.split(",") if a.strip()]
    bad = [r for r in robots if r not in assets.ROBOTS] + [a for a in algos if a not in ("ppo", "sac")]
    if bad or args.repeats < 1 or args.ppo_steps < 1 or args.sac_steps < 1:
        print(f"error: bad argument {bad[0] if bad else 'count'!r}; robots: {', '.join(assets.ROBOTS)}; "
              "algos: ppo, sac; counts positive", file=sys.stderr)
        return 2
    out = {"robots": {}, "torch_threads": torch.get_num_threads(), "cpu_count": os.cpu_count(),
           "load_avg_1min": os.getloadavg()[0]}
    for robot in robots:
        out["robots"][robot] = {}
        for algo in algos:
            steps = args.ppo_steps if algo == "ppo" else args.sac_steps
            pairs = [measure(robot, algo, steps, seed=i) for i in range(args.repeats)]
            runs = [p[1] for p in pairs]
            res = {"steps_per_s": statistics.median(runs), "min": min(runs), "max": max(runs),
                   "agent_steps_per_s": statistics.median(p[0] for p in pairs),
                   "runs": runs, "agent_steps_per_run": steps}
            out["robots"][robot][algo] = res
            if not args.json:
                print(f"{robot:14s} {algo}: {res['steps_per_s']:8.0f} env steps/s "
                      f"({res['agent_steps_per_s']:.0f} decisions/s; median of {args.repeats}, "
                      f"{res['min']:.0f}–{res['max']:.0f})", flush=True)
    out["load_avg_1min_end"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
