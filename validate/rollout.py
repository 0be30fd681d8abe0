"""One way to run a robot in a simulator: an agent, an environment, explicit stop rules.

Plan replay (:mod:`validate.replay`), plan rollouts and policy evaluation (:mod:`validate.rl`)
and the iLQR refinement's line search (:mod:`validate.controllers.ilqr`) all call
:func:`simulate`. The caller puts the environment in its start state (``env.set_state`` of a
plan's first node, or ``env.reset(seed)``) and gives the number of steps.

The agent interface (plan trackers in :mod:`validate.controllers` and learned policies in
:mod:`validate.rl.policy` implement it, directly or through :class:`PolicyAgent`)::

    agent.prepare(plan, env, t, X_ref, U_ref)   # offline work (trackers; policies: nothing)
    agent.act(k, x, obs) -> u                   # (nu,) control for step k at state x (2 nv,)
    agent.describe() -> dict                    # settings and what the offline work found
    agent.action_repeat                         # env steps each output is held for (default 1)

Step k: the agent's output at the current state is clipped to the actuators' ``ctrlrange``
and held for one env step (zero-order hold). Stop rules, in the order they are checked:

* ``nan``: a non-finite control (nothing simulated) or state;
* ``mujoco_warning``: MuJoCo raised a warning during the step (its state is then invalid);
* ``fallen``: ``env.fallen()`` — with ``StopRules.fall = "stop"`` the run ends there, with
  ``"mark"`` its time is noted and the run goes on (the cost then covers the whole horizon),
  with ``"ignore"`` it is not checked;
* ``base_error``: the base is farther than ``StopRules.base_error_m`` from the reference.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from validate.sim import Recorder, checked_step

FALL_RULES = ("stop", "mark", "ignore")


@dataclass(frozen=True)
class StopRules:
    """When a run ends before its last step (see the module docstring)."""

    fall: str = "stop"
    base_error_m: float | None = None

    def __post_init__(self):
        if self.fall not in FALL_RULES:
            raise ValueError(f"fall rule {self.fall!r} is unknown; allowed: {', '.join(FALL_RULES)}")


@dataclass
class Run:
    """What :func:`simulate` did. Step counts are env steps from the start (sample 0).

    Attributes:
        steps: steps simulated (valid samples − 1).
        stop_reason: None (ran to the end), ``nan``, ``mujoco_warning``, ``fallen`` or ``base_error``.
        stop_step: the sample at which the run counts as stopped (a fall under ``"mark"`` included).
        fell_step: first sample at which the robot had fallen (None: never, or not checked).
        env_return: sum of the env's rewards over the simulated steps.
        X: (steps + 1, 2 nv) states, U: (steps, nu) applied controls.
        recorder: the recording (``record=True``), else None.
        wall_s: wall-clock of the loop, s.
    """

    steps: int
    stop_reason: str | None
    stop_step: int | None
    fell_step: int | None
    env_return: float
    X: np.ndarray
    U: np.ndarray
    recorder: Recorder | None
    wall_s: float

    def stop_meta(self, t0: float, dt: float) -> dict:
        """The recorded trajectory's ``stopped``, ``stop_reason``, ``stop_time_s``, ``fell_at_s``."""
        def at(k):
            return None if k is None else float(t0 + k * dt)
        return {"stopped": self.stop_reason is not None, "stop_reason": self.stop_reason,
                "stop_time_s": at(self.stop_step), "fell_at_s": at(self.fell_step)}


class PolicyAgent:
    """A learned policy (``ctrl = policy(obs)``, with ``name`` and ``action_repeat``) as an agent."""

    def __init__(self, policy):
        self.policy = policy
        self.name = getattr(policy, "name", "policy")
        self.action_repeat = max(1, int(getattr(policy, "action_repeat", 1)))

    def prepare(self, plan, env, t, X_ref, U_ref) -> None:
        pass

    def act(self, k: int, x: np.ndarray, obs) -> np.ndarray:
        return np.asarray(self.policy(obs), dtype=float).reshape(-1)

    def describe(self) -> dict:
        return {"name": self.name, "action_repeat": self.action_repeat}


def simulate(env, agent, steps: int, rules: StopRules = StopRules(), reference_base: np.ndarray | None = None,
             base_dofs=None, record: bool = True, obs=None, t0: float = 0.0, meta: dict | None = None) -> Run:
    """Run ``agent`` for up to ``steps`` env steps from the env's current state.

    Args:
        env: an unwrapped env of :mod:`envs` (``validate.sim.make_env``), in its start state.
        agent: see the module docstring.
        steps: number of env steps.
        rules: the stop rules.
        reference_base: (steps + 1, len(base_dofs)) reference base positions for the
            ``base_error`` rule (needed when ``rules.base_error_m`` is set).
        base_dofs: qpos indices of the base position.
        record: keep a :class:`validate.sim.Recorder` of the run (started at ``t0``).
        obs: the observation of the start state (policies; ``env.reset`` returns it).
        meta: extra meta of the recording.
    """
    if rules.base_error_m is not None and (reference_base is None or base_dofs is None):
        raise ValueError("the base_error rule needs reference_base and base_dofs")
    nq, nu = env.model.nq, env.model.nu
    lo, hi = env.model.actuator_ctrlrange.T
    repeat = max(1, int(getattr(agent, "action_repeat", 1)))
    rec = None
    if record:
        rec = Recorder(env, meta=meta)
        rec.start(float(t0))
    X = np.empty((steps + 1, 2 * nq))
    U = np.empty((steps, nu))
    X[0, :nq], X[0, nq:] = env.data.qpos, env.data.qvel
    total, fell, reason, stop_k, done = 0.0, None, None, None, 0
    warnings0 = env.mujoco_warnings()
    u = None
    t_start = time.perf_counter()
    for k in range(steps):
        if k % repeat == 0:
            u = np.clip(agent.act(k, X[k], obs), lo, hi)
            if not np.all(np.isfinite(u)):
                reason, stop_k = "nan", k
                break
        (obs, reward, _, _, info), reason = checked_step(env, u, warnings0)
        if reason is not None:  # that step's state is invalid: not kept
            stop_k = k + 1
            break
        total += float(reward)
        U[k] = u
        X[k + 1, :nq], X[k + 1, nq:] = env.data.qpos, env.data.qvel
        if rec is not None:
            rec.step(u)
        done = k + 1
        if rules.fall != "ignore" and fell is None and info["fallen"]:  # env.step's Task.fallen
            fell = done
            if rules.fall == "stop":
                reason, stop_k = "fallen", done
                break
        if rules.base_error_m is not None and \
                np.linalg.norm(X[done, base_dofs] - reference_base[done]) > rules.base_error_m:
            reason, stop_k = "base_error", done
            break
    if reason is None and fell is not None:  # "mark": the run counts as stopped at the fall
        reason, stop_k = "fallen", fell
    return Run(steps=done, stop_reason=reason, stop_step=stop_k, fell_step=fell, env_return=total,
               X=X[:done + 1], U=U[:done], recorder=rec, wall_s=time.perf_counter() - t_start)
