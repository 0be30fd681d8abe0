"""One training run of PPO or SAC on one robot (stable-baselines3, CPU, one torch thread).

``train(robot, algo, ...)`` writes into its run folder (default ``results/rl/<robot>_<algo>_s<seed>``,
git-ignored):

=====================  =====================================================================
``train.json``         the run: robot, algo, seed, sim_contact, hyperparameters, env settings,
                       status (``running`` → ``done``), wall-clock s, env steps, versions
``model.zip``          the final model (SB3 format)
``vecnormalize.pkl``   its observation-normalisation statistics (VecNormalize)
``best_model.zip``     (+ ``best_vecnormalize.pkl``) the periodic evaluation's best (lowest
                       mean task cost J), when periodic evaluation is on
``progress.csv``       SB3's CSV log (``rollout/ep_rew_mean``, losses, fps, ...)
``evals.csv``          periodic deterministic evaluation: steps, wall-clock, goal error, J,
                       success, fell (3 seeds, training contact variant)
``monitor/``           per-env episode returns and lengths (SB3 Monitor CSVs)
``checkpoints/``       ``model_<steps>_steps.zip`` + ``model_vecnormalize_<steps>_steps.pkl``
=====================  =====================================================================

Progress: a log line every ``log_every_s`` seconds (steps, steps/s, mean episode return,
ETA) or a progress bar (``progress_bar=True``, needs tqdm and rich). Reproducible: ``seed``
seeds torch, numpy, the envs' resets and the action sampling; one torch thread
(``torch.set_num_threads(1)``: two threads measured 20× slower on this 2-core machine).
"""
from __future__ import annotations

import csv
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from assets.outputs import write_text
from validate.rl.algos import algo_class, algo_settings
from validate.rl.hyperparams import hyperparams
from validate.rl.runs import EVALS_FILE, MODEL_FILE, RUN_FILE, VECNORM_FILE, default_run_dir, vecnormalize_path


def _command_line() -> str:
    """How this process was started, as typed (``python -m validate rl train ...``)."""
    argv = list(sys.argv)
    if argv and argv[0].endswith(os.path.join("validate", "__main__.py")):
        argv = ["-m", "validate", *argv[1:]]
    elif argv and argv[0].endswith(os.path.join("validate", "rl", "cli.py")):
        argv = ["-m", "validate.rl.cli", *argv[1:]]
    return " ".join(["python", *argv])


def _write_json(path: Path, data: dict) -> None:
    write_text(path, json.dumps(data, indent=2, sort_keys=True, default=float) + "\n")


class _LivePolicy:
    """The model being trained as ``ctrl = policy(obs)`` (current VecNormalize statistics)."""

    action_repeat = 1

    def __init__(self, model, vecnorm, robot, action_repeat):
        from validate.rl.policy import ctrl_range

        self.model, self.vecnorm, self.name = model, vecnorm, "live"
        self.action_repeat = action_repeat
        lo, hi = ctrl_range(robot)
        self._mid, self._half = (hi + lo) / 2.0, (hi - lo) / 2.0

    def __call__(self, obs):
        o = np.asarray(obs, dtype=np.float64)[None]
        if self.vecnorm is not None:
            o = self.vecnorm.normalize_obs(o)
        action, _ = self.model.predict(o.astype(np.float32), deterministic=True)
        return self._mid + self._half * np.clip(np.asarray(action, dtype=float).reshape(-1), -1, 1)


def _callbacks(run_dir: Path, robot: str, sim_contact: str, total: int, n_envs: int,
               log_every_s: float, checkpoint_every: int, eval_every: int, eval_seeds: int,
               action_repeat: int, stream, curriculum=None, max_wall_s: float | None = None):
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

    class Progress(BaseCallback):
        """Log line every ``log_every_s``; periodic deterministic evaluation every ``eval_every``."""

        def __init__(self):
            super().__init__()
            self.t0 = time.time()
            self.last_log = self.t0
            self.next_eval = 0
            self.best = np.inf
            self.eval_rows = []

        def _log(self, final=False):
            now = time.time()
            steps = self.num_timesteps
            rate = steps / max(now - self.t0, 1e-9)
            buf = self.model.ep_info_buffer
            ret = np.mean([e["r"] for e in buf]) if buf else float("nan")
            eta = (total - steps) / rate if rate > 0 else float("nan")
            print(f"[rl train] {robot} {type(self.model).__name__.lower()} {steps}/{total} steps "
                  f"({100.0 * steps / total:.1f}%) {rate:.0f} steps/s ep_return {ret:.2f} "
                  f"wall {now - self.t0:.0f}s" + ("" if final else f" eta {eta:.0f}s"),
                  file=stream, flush=True)
            self.last_log = now

        def _evaluate(self):
            from validate.rl.metrics import rl_metrics
            from validate.rl.rollout import rollout

            vn = self.model.get_vec_normalize_env()
            policy = _LivePolicy(self.model, vn, robot, action_repeat)
            rows = []
            for s in range(eval_seeds):
                traj, _ = rollout(policy, robot, sim_contact, seed=10_000 + s)
                rows.append(rl_metrics(traj, robot, traj.meta["goal"]))
            row = {"steps": self.num_timesteps, "wall_s": round(time.time() - self.t0, 1),
                   "final_goal_error_m": float(np.mean([r["final_goal_error_m"] for r in rows])),
                   "cost_J": float(np.mean([r["cost_J"] for r in rows])),
                   "success_rate": float(np.mean([r["success"] for r in rows])),
                   "fell_rate": float(np.mean([r["fell_at_s"] is not None for r in rows]))}
            path = run_dir / EVALS_FILE
            new = not path.exists()
            with open(path, "a", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(row))
                if new:
                    w.writeheader()
                w.writerow(row)
            print(f"[rl eval]  {robot} steps {row['steps']} goal error {row['final_goal_error_m']:.3f} m "
                  f"J {row['cost_J']:.2f} success {row['success_rate']:.2f} fell {row['fell_rate']:.2f}",
                  file=stream, flush=True)
            if row["cost_J"] < self.best:
                self.best = row["cost_J"]
                self.model.save(str(run_dir / "best_model.zip"))
                if vn is not None:
                    vn.save(str(run_dir / "best_vecnormalize.pkl"))

        def _on_step(self):
            if max_wall_s and time.time() - self.t0 >= max_wall_s:
                print(f"[rl train] wall-clock budget of {max_wall_s:.0f} s reached at "
                      f"{self.num_timesteps} steps: stopping", file=stream, flush=True)
                return False
            if eval_every and self.num_timesteps >= self.next_eval:
                self.next_eval += eval_every
                self._evaluate()
            if log_every_s and time.time() - self.last_log >= log_every_s:
                self._log()
            return True

        def _on_training_end(self):
            if eval_every:
                self._evaluate()
            self._log(final=True)

    class GoalCurriculum(BaseCallback):
        """Grow the upper end of the training goal range linearly (see ``wrappers.RandomGoal``)."""

        def __init__(self, lo, hi_start, hi_end, fraction):
            super().__init__()
            self.lo, self.h0, self.h1, self.frac = lo, hi_start, hi_end, fraction
            self.last = None

        def _on_step(self):
            p = min(1.0, self.num_timesteps / max(self.frac * total, 1.0))
            hi = round(self.h0 + p * (self.h1 - self.h0), 3)
            if hi != self.last:
                self.training_env.env_method("set_goal_range", self.lo, hi)
                self.last = hi
            return True

    cbs = [Progress()]
    if curriculum is not None:
        cbs.append(GoalCurriculum(*curriculum))
    if checkpoint_every:
        cbs.append(CheckpointCallback(save_freq=max(checkpoint_every // n_envs, 1),
                                      save_path=str(run_dir / "checkpoints"), name_prefix="model",
                                      save_vecnormalize=True))
    return CallbackList(cbs)


def train(robot: str, algo: str, timesteps: int | None = None, seed: int = 0,
          out: str | Path | None = None, sim_contact: str = "mujoco", *,
          n_envs: int | None = None, overrides: dict | None = None, env_overrides: dict | None = None,
          log_every_s: float = 30.0, progress_bar: bool = False, checkpoint_every: int | None = None,
          eval_every: int | None = None, eval_seeds: int = 3, max_minutes: float | None = None,
          init_from: str | Path | None = None, stream=None) -> dict:
    """Train ``algo`` on ``robot`` for ``timesteps`` agent steps (SB3's ``total_timesteps``: policy
    decisions; each is ``action_repeat`` env steps of 0.01 s, ``train.json`` records both);
    return the run summary (``train.json``).

    ``overrides`` / ``env_overrides`` replace entries of :func:`validate.rl.hyperparams.hyperparams`
    (e.g. ``{"learning_rate": 1e-4}``, ``{"max_episode_steps": 500}``). ``eval_every`` agent steps
    (default: off below 200k steps, else every 10 % of the run) a deterministic evaluation is
    logged to ``evals.csv`` and the best model kept. Checkpoints every ``checkpoint_every``
    agent steps (default: every 10 % of the run, off below 50k). ``max_minutes``: stop early (and
    save as usual) when the training wall-clock exceeds it; ``train.json`` then says
    ``stopped_by = "wall_clock_budget"`` and ``env_steps`` is what was reached. ``init_from``: a
    model ``.zip`` (final, best or checkpoint) of an earlier run to continue from, with its
    VecNormalize statistics; ``train.json`` records it under ``parent`` (the steps the parent had
    trained; its wall-clock up to that checkpoint is in the parent's ``evals.csv``).
    ``learning_rate`` / ``clip_range`` may be ``"lin_<v>"`` (linear decay to 0, the zoo's notation).
    """
    import torch

    torch.set_num_threads(1)
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from validate.rl.wrappers import env_id, make_training_env

    env_id(robot)  # validates the robot name
    stream = sys.stdout if stream is None else stream
    hp, env_cfg = hyperparams(algo, robot)
    hp.update(overrides or {})
    env_cfg.update(env_overrides or {})
    if n_envs is not None:
        hp["n_envs"] = int(n_envs)
    default_total = hp.pop("n_timesteps")
    total = int(default_total if timesteps is None else timesteps)
    if total < 1:
        raise ValueError(f"timesteps must be positive, got {total}")
    n = int(hp.pop("n_envs"))
    if eval_every is None:
        eval_every = 0 if total < 200_000 else max(total // 10, 1)
    if checkpoint_every is None:
        checkpoint_every = 0 if total < 50_000 else max(total // 10, 1)
    run_dir = Path(out) if out is not None else default_run_dir(robot, algo, seed)
    init_path = Path(init_from) if init_from is not None else None
    if init_path is not None and not init_path.is_file():
        raise ValueError(f"--init-from {str(init_path)!r} is not a model file")
    curriculum = None
    goal_range = env_cfg.get("goal_range")
    if goal_range is not None and env_cfg.get("goal_curriculum") is not None:
        h0, frac = (float(v) for v in env_cfg["goal_curriculum"])
        curriculum = (float(goal_range[0]), h0, float(goal_range[1]), frac)
        goal_range = (curriculum[0], max(curriculum[0], h0))
    wrapper_kw = dict(max_episode_steps=env_cfg["max_episode_steps"],
                      action_repeat=env_cfg["action_repeat"], goal_range=goal_range,
                      respawn_on_fall=bool(env_cfg.get("respawn_on_fall", False)),
                      rest_bonus=float(env_cfg.get("rest_bonus", 0.0)),
                      goal_starts=env_cfg.get("goal_starts"), plan_starts=env_cfg.get("plan_starts"))
    kwargs, pk = algo_settings(hp)
    if init_path is None:  # bad settings are bad input: found before the run folder exists
        _check_settings(algo, lambda: make_training_env(robot, sim_contact, train=True, **wrapper_kw), pk, kwargs)

    import mujoco
    import stable_baselines3

    from assets.provenance import environment

    info = {
        "robot": robot, "algo": algo, "seed": int(seed), "sim_contact": sim_contact,
        "timesteps": total, "n_envs": n, "hyperparams": hp, "env": env_cfg,
        "normalize_obs": bool(env_cfg["normalize_obs"]),
        "status": "running", "started_at": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "command": _command_line(),
        "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
                     "mujoco": mujoco.__version__, "python": platform.python_version()},
        "environment": environment(),
        "cpu_count": os.cpu_count(), "torch_threads": torch.get_num_threads(),
    }
    set_random_seed(seed)
    init_vec = None
    if init_path is not None:
        parent = init_path.parent.parent if init_path.parent.name == "checkpoints" else init_path.parent
        init_vec = vecnormalize_path(parent, init_path, init_path.name == MODEL_FILE)
        info["init_from"] = str(init_path)
        try:
            pinfo = json.loads((parent / RUN_FILE).read_text())
            steps_done = int(init_path.stem.split("_")[-2]) if init_path.stem.endswith("_steps") \
                else int(pinfo.get("agent_steps", 0))
            info["parent"] = {"run": str(parent), "agent_steps": steps_done,
                              "env_steps": steps_done * int(pinfo["env"]["action_repeat"]),
                              "wall_clock_s_total": pinfo.get("wall_clock_s")}
        except (OSError, ValueError, KeyError):
            info["parent"] = {"run": str(parent)}
    run_dir.mkdir(parents=True, exist_ok=True)
    _write_json(run_dir / RUN_FILE, info)
    venv = make_vec_env(lambda: make_training_env(robot, sim_contact, train=True, **wrapper_kw), n_envs=n,
                        seed=seed, monitor_dir=str(run_dir / "monitor"), vec_env_cls=DummyVecEnv)
    if init_path is not None and (env_cfg["normalize_obs"] or env_cfg["normalize_reward"]):
        venv = VecNormalize.load(str(init_vec), venv)  # the parent's statistics, still updated
        venv.training = True
    elif env_cfg["normalize_obs"] or env_cfg["normalize_reward"]:
        venv = VecNormalize(venv, norm_obs=bool(env_cfg["normalize_obs"]),
                            norm_reward=bool(env_cfg["normalize_reward"]), gamma=hp.get("gamma", 0.99))
    if init_path is None:
        model = algo_class(algo)("MlpPolicy", venv, seed=seed, device="cpu", verbose=0,
                                 policy_kwargs=pk, **kwargs)
    else:
        model = algo_class(algo).load(str(init_path), env=venv, device="cpu",
                                      custom_objects={k: v for k, v in kwargs.items()
                                                      if k in ("learning_rate", "clip_range", "ent_coef")})
        model.set_random_seed(seed)
    model.set_logger(configure(str(run_dir), ["csv"]))
    callbacks = _callbacks(run_dir, robot, sim_contact, total, n, log_every_s, checkpoint_every,
                           eval_every, eval_seeds, env_cfg["action_repeat"], stream, curriculum,
                           None if max_minutes is None else 60.0 * float(max_minutes))
    t0 = time.time()
    interrupted = False
    try:
        model.learn(total_timesteps=total, callback=callbacks, progress_bar=progress_bar)
    except KeyboardInterrupt:  # keep what was learnt, complete and marked as interrupted
        interrupted = True
    wall = time.time() - t0
    model.save(str(run_dir / MODEL_FILE))
    if isinstance(venv, VecNormalize):
        venv.save(str(run_dir / VECNORM_FILE))
    steps = int(model.num_timesteps) * int(env_cfg["action_repeat"])
    dt = float(venv.get_attr("unwrapped")[0].dt) if hasattr(venv, "get_attr") else float("nan")
    info.update(status="interrupted" if interrupted else "done", finished_at=time.strftime("%Y-%m-%dT%H:%M:%S"),
                stopped_by="interrupt" if interrupted else
                ("wall_clock_budget" if model.num_timesteps < total else "timesteps"),
                max_minutes=max_minutes,
                wall_clock_s=wall, env_steps=steps, agent_steps=int(model.num_timesteps),
                env_steps_per_s=steps / max(wall, 1e-9), control_period_s=dt, simulated_s=steps * dt)
    venv.close()
    _write_json(run_dir / RUN_FILE, info)
    if interrupted:
        from assets.cli import kept

        kept(f"run folder {run_dir} (model at {int(model.num_timesteps)} agent steps, status interrupted)")
        raise KeyboardInterrupt
    return {**info, "run_dir": str(run_dir)}


def _check_settings(algo: str, make_one_env, policy_kwargs: dict, kwargs: dict) -> None:
    """Build ``algo`` once on a single unmonitored env: stable-baselines3 rejects bad
    hyperparameter values (types, ranges) here, before anything is written (ValueError)."""
    import warnings

    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([make_one_env])
    try:
        with warnings.catch_warnings():  # advice on batch sizes is for the real run, not this check
            warnings.simplefilter("ignore")
            algo_class(algo)("MlpPolicy", venv, device="cpu", verbose=0, policy_kwargs=policy_kwargs, **kwargs)
    except Exception as exc:  # SB3 signals bad settings by AssertionError, TypeError, ValueError, ...
        raise ValueError(f"{algo} rejects these settings ({type(exc).__name__}: "
                         f"{str(exc).strip().splitlines()[0] if str(exc).strip() else 'invalid value'})") from None
    finally:
        venv.close()
