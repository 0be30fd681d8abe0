"""The stable-baselines3 algorithm classes by name (``ppo``, ``sac``); importing this module
does not import stable-baselines3, :func:`algo_class` does."""
from __future__ import annotations

from validate.rl import ALGOS


def algo_class(algo: str):
    """The stable-baselines3 class of ``algo`` (imports stable-baselines3)."""
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r}; allowed: {', '.join(ALGOS)}")
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def _activation(name):
    import torch.nn as nn

    if not isinstance(name, str):
        return name
    table = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "gelu": nn.GELU}
    if name not in table:
        raise ValueError(f"unknown activation {name!r}; allowed: {', '.join(table)}")
    return table[name]


def schedule(value):
    """``"lin_<v>"`` → SB3 schedule decaying linearly from v to 0; numbers unchanged."""
    if isinstance(value, str) and value.startswith("lin_"):
        v = float(value[4:])
        return lambda progress_remaining: progress_remaining * v
    return value


def algo_settings(hp: dict) -> tuple[dict, dict]:
    """(constructor kwargs, policy_kwargs) of the algorithm from a hyperparameter table (the
    zoo-style YAML of :mod:`validate.rl.hyperparams`): ``lin_<v>`` learning rates and clip
    ranges become schedules, activation names become torch classes. ``hp`` is not changed."""
    kwargs = dict(hp)
    for key in ("learning_rate", "clip_range"):
        if key in kwargs:
            kwargs[key] = schedule(kwargs[key])
    pk = dict(kwargs.pop("policy_kwargs", {}) or {})
    if "activation_fn" in pk:
        pk["activation_fn"] = _activation(pk["activation_fn"])
    return kwargs, pk
