"""PPO and SAC settings, in the manner of rl-baselines3-zoo's MuJoCo ``Hopper`` entries.

Starting points (rl-baselines3-zoo, ``hyperparams/ppo.yml`` ``Hopper-v4`` and
``hyperparams/sac.yml`` ``Hopper-v3`` = its ``mujoco-defaults``):

PPO ``Hopper-v4`` (tuned in the zoo)::

    normalize: true   n_envs: 1   n_timesteps: 1e6   batch_size: 32   n_steps: 512
    gamma: 0.999   learning_rate: 9.80828e-05   ent_coef: 0.00229519   clip_range: 0.2
    n_epochs: 5   gae_lambda: 0.99   max_grad_norm: 0.7   vf_coef: 0.835671
    policy_kwargs: log_std_init=-2, ortho_init=False, activation_fn=ReLU,
                   net_arch=dict(pi=[256, 256], vf=[256, 256])

SAC ``Hopper-v3``::

    n_timesteps: 1e6   learning_starts: 10000   (SB3 defaults otherwise: learning_rate 3e-4,
    buffer_size 1e6, batch_size 256, tau 0.005, gamma 0.99, train_freq 1, gradient_steps 1,
    ent_coef auto, net_arch [256, 256])

What we change, and why (each measured here, see the README's RL section):

* **Episodes** (``validate.rl.wrappers``): no termination on a fall in training (the env's
  reward is a pure cost, so with termination falling at once is optimal); episode length
  ``max_episode_steps`` below.
* **PPO ``n_envs`` 8, ``n_steps`` 256, ``batch_size`` 256** instead of 1 / 512 / 32: the envs
  step at ~40k steps/s, so PPO is bound by the network; 8 envs in one ``DummyVecEnv`` batch the
  forward passes (measured 2.9k env steps/s against 0.8k for the zoo's single env and
  batch 32, one thread, this machine).
* **Observation normalisation** (VecNormalize, statistics saved with the model, frozen at
  evaluation) for both algorithms; **no reward normalisation**: the first random episodes
  flail on the ground and cost ~1e3 per second, and VecNormalize's running return variance
  keeps that scale long after, shrinking the useful signal by orders of magnitude
  (measured: PPO with ``norm_reward`` learned to lie still, return −200 after 600k steps,
  worse than the zero action's −110).
* ``gamma``: the zoo's 0.999 (Hopper's 1000-step episodes) would look 10 s ahead; our
  episodes are 2–5 s, so 0.99 (1 s).

Everything here is plain data (no stable-baselines3 import); ``validate.rl.train`` turns
``policy_kwargs["activation_fn"]`` (a name) into the torch class.
"""
from __future__ import annotations

import copy

from validate.rl import ALGOS

PPO_ZOO_HOPPER = dict(
    n_envs=1, n_timesteps=1_000_000, batch_size=32, n_steps=512, gamma=0.999,
    learning_rate=9.80828e-05, ent_coef=0.00229519, clip_range=0.2, n_epochs=5,
    gae_lambda=0.99, max_grad_norm=0.7, vf_coef=0.835671,
    policy_kwargs=dict(log_std_init=-2.0, ortho_init=False, activation_fn="relu",
                       net_arch=dict(pi=[256, 256], vf=[256, 256])),
)
SAC_ZOO_HOPPER = dict(
    n_envs=1, n_timesteps=1_000_000, learning_starts=10_000, learning_rate=3e-4,
    buffer_size=1_000_000, batch_size=256, tau=0.005, gamma=0.99, train_freq=1,
    gradient_steps=1, ent_coef="auto", policy_kwargs=dict(net_arch=[256, 256]),
)

#: our settings per algorithm (the zoo's, with the changes of the module docstring)
DEFAULTS = {
    "ppo": {**copy.deepcopy(PPO_ZOO_HOPPER),
            "n_envs": 8, "n_steps": 256, "batch_size": 256, "gamma": 0.99,
            "n_timesteps": 3_000_000},
    "sac": {**copy.deepcopy(SAC_ZOO_HOPPER), "n_timesteps": 300_000},
}

#: wrapper / episode settings per algorithm (``validate.rl.wrappers.make_env``)
ENV_DEFAULTS = {
    "ppo": dict(max_episode_steps=200, action_repeat=1, normalize_obs=True, normalize_reward=False,
                goal_range=None),
    "sac": dict(max_episode_steps=200, action_repeat=1, normalize_obs=True, normalize_reward=False,
                goal_range=None),
}

#: per-robot overrides {robot: {algo: {key: value}}}
ROBOT_OVERRIDES: dict[str, dict[str, dict]] = {}


def hyperparams(algo: str, robot: str) -> tuple[dict, dict]:
    """(algorithm kwargs incl. ``n_envs`` and ``n_timesteps``, env settings) for ``algo`` on ``robot``."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; allowed: {', '.join(ALGOS)}")
    hp = copy.deepcopy(DEFAULTS[algo])
    env = copy.deepcopy(ENV_DEFAULTS[algo])
    for key, value in ROBOT_OVERRIDES.get(robot, {}).get(algo, {}).items():
        (env if key in env else hp)[key] = copy.deepcopy(value)
    return hp, env
