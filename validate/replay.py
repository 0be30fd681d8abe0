"""Replay a plan in its robot's Gymnasium environment and measure the mismatch.

    result = replay(plan, controller="tvlqr", sim_contact="mujoco")
    result.sim_trajectory   # Trajectory, samples every simulation step (2 ms)
    result.metrics          # dict, see validate.metrics (plus the replay's own keys)

Procedure: the environment of ``plan.meta["robot"]`` with ``frame_skip = 1`` (one step = one
MJCF timestep, 2 ms) and the chosen simulator contact variant starts from the plan's first
state (``env.set_state``). At step k, t_k = t_0 + k·dt, the reference ``(x_plan(t_k), u_plan(t_k))``
comes from ``plan.sample`` (the plan scheme's own interpolant), the controller's output is
clipped to ``ctrlrange`` and held for the step (zero-order hold). The horizon is the plan's
(``floor(duration / dt)`` steps).

Divergence stops the run and is reported with its time, never raised:

* ``nan``: a non-finite state;
* ``mujoco_warning``: MuJoCo raised a warning during the step (it resets the state on a bad
  acceleration; that sample is dropped);
* ``fallen``: ``env.fallen()`` (torso too low or tilted, the environment's own test);
* ``base_error``: the base position is more than ``divergence_threshold_m`` (0.25 m) from the
  plan's — for the trackers that follow the plan (``open_loop``, ``pd``, ``tvlqr``, ``ilqr``),
  not for ``mpc``, which re-plans to the goal from the measured state and may leave the plan's
  path on its way (:meth:`validate.controllers.base.Controller.stop_rules`;
  ``stop_on_divergence`` True/False forces the rule on/off for every controller).

The simulated trajectory ends at the last valid sample.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import envs
from assets.provenance import environment
from trajopt.trajectory import Trajectory, TrajectoryError
from validate import metrics as M
from validate.controllers import CONTROLLERS, get_controller
from validate.rollout import StopRules, simulate
from validate.sim import make_env


#: per-solve timing of an online controller (``mpc``; None for the others), ms, and its
#: deadline misses in real-time mode
TIMING_KEYS = ("solve_time_p50_ms", "solve_time_p90_ms", "solve_time_max_ms", "deadline_misses")


class ReplayError(ValueError):
    """Bad input to a replay (unknown name, wrong plan); the message says what is allowed."""


@dataclass
class ReplayResult:
    sim_trajectory: Trajectory
    metrics: dict
    info: dict = field(default_factory=dict)


def check_plan(plan: Trajectory, robot: str | None = None) -> str:
    """The plan's robot, after checking that the plan fits that robot's model (ReplayError)."""
    if not isinstance(plan, Trajectory):
        raise ReplayError(f"plan must be a Trajectory, got {type(plan).__name__}")
    prob = plan.meta.get("robot")
    if prob not in envs.ENV_IDS:
        raise ReplayError(f"plan meta names robot {prob!r}; allowed: {', '.join(envs.ENV_IDS)}")
    if robot is not None and robot != prob:
        raise ReplayError(f"plan is for robot {prob!r}, not {robot!r}")
    kin = M.kinematics(prob)
    m = kin.model
    if plan.q.shape[1] != m.nq or plan.u.shape[1] != m.nu or plan.contact_force.shape[1] != len(kin.sites):
        raise ReplayError(f"plan shapes (nq={plan.q.shape[1]}, nu={plan.u.shape[1]}, "
                          f"nc={plan.contact_force.shape[1]}) do not match robot {prob!r} "
                          f"(nq={m.nq}, nu={m.nu}, nc={len(kin.sites)})")
    return prob


def load_plan(path: str | Path, robot: str | None = None) -> Trajectory:
    """``Trajectory.load`` + :func:`check_plan`; every problem is a ReplayError."""
    try:
        plan = Trajectory.load(path)
    except TrajectoryError as exc:
        raise ReplayError(str(exc)) from None
    check_plan(plan, robot)
    return plan


def prepare_controller(ctrl, plan: Trajectory, env):
    """Sample the plan at the env's steps and let ``ctrl`` do its offline work on it.

    Returns ``(n, t (n+1,), X_ref (n+1, 2 nv), prepare_s)``: n = ⌊duration / dt⌋ steps, the
    step times t_k = t_0 + k·dt, the reference states x_plan(t_k) (the scheme's own interpolant)
    and the wall-clock of ``ctrl.prepare`` (which sees the first n samples and controls)."""
    t = plan.step_times(env.dt)
    n = len(t) - 1
    qr, vr, ur = plan.sample(t)
    X_ref = np.concatenate((qr, vr), axis=1)
    t0 = time.perf_counter()
    ctrl.prepare(plan, env, t[:n], X_ref[:n], ur[:n])
    return n, t, X_ref, time.perf_counter() - t0


def start_at_plan(env, plan: Trajectory, start_noise: float = 0.0, seed: int = 0) -> None:
    """Put ``env`` at the plan's first state (after a deterministic reset); ``start_noise`` > 0
    adds ``start_noise`` × N(0, 1) (generator ``seed``) to every qpos and qvel entry (m or rad,
    m/s or rad/s): the same replay from a start that differs below any physical meaning, to
    measure how much an outcome depends on rounding-level differences."""
    env.reset(seed=0)
    q, v = plan.q[0], plan.v[0]
    if start_noise:
        rng = np.random.default_rng(seed)
        q, v = q + start_noise * rng.standard_normal(q.shape), v + start_noise * rng.standard_normal(v.shape)
    env.set_state(q, v)


def replay(plan: Trajectory, controller: str = "open_loop", sim_contact: str = "mujoco",
           controller_options: dict | None = None, divergence_threshold_m: float = M.DIVERGENCE_THRESHOLD_M,
           stop_on_divergence: bool | None = None, env=None, plan_name: str | None = None,
           start_noise: float = 0.0, seed: int = 0) -> ReplayResult:
    """Run ``plan`` under ``controller`` in simulator variant ``sim_contact``.

    Args:
        plan: the planned Trajectory (its meta names the robot and goal).
        controller: a name of :data:`validate.controllers.CONTROLLERS`.
        sim_contact: a name of :data:`envs.SIM_CONTACTS`.
        controller_options: keyword arguments of the controller (gains, weights).
        divergence_threshold_m: base-position error that counts as divergence, m.
        stop_on_divergence: stop the run at that divergence (NaN, warnings, falls always stop);
            None (default): the controller's own rule (:meth:`Controller.stop_rules`): trackers
            that follow the plan stop there, ``mpc`` (re-plans to the goal) only when it falls.
        env: an environment from :func:`validate.sim.make_env` to reuse (same robot, variant).
        plan_name: what the metrics' ``plan`` entry says (e.g. the plan's file name).
        start_noise, seed: perturb the start state (:func:`start_at_plan`; 0: the plan's own).
    """
    robot = check_plan(plan)
    if controller not in CONTROLLERS:
        raise ReplayError(f"unknown controller {controller!r}; allowed: {', '.join(CONTROLLERS)}")
    if sim_contact not in envs.SIM_CONTACTS:
        raise ReplayError(f"unknown sim contact {sim_contact!r}; allowed: {', '.join(envs.SIM_CONTACTS)}")
    if not (math.isfinite(divergence_threshold_m) and divergence_threshold_m > 0):
        raise ReplayError(f"divergence threshold must be a positive number of metres, got {divergence_threshold_m!r}")
    try:
        ctrl = get_controller(controller, **(controller_options or {}))
    except (TypeError, ValueError) as exc:
        raise ReplayError(str(exc)) from None
    goal = plan.meta.get("goal")
    if env is None:
        env = make_env(robot, sim_contact, goal=goal, task=plan.meta.get("task"))
    elif env.robot != robot or env.sim_contact != sim_contact:
        raise ReplayError(f"env is {env.robot}/{env.sim_contact}, the replay needs {robot}/{sim_contact}")

    dt = env.dt
    n, t, X_ref, prepare_s = prepare_controller(ctrl, plan, env)
    base = M.kinematics(robot).base_dofs
    if not (math.isfinite(start_noise) and start_noise >= 0):
        raise ReplayError(f"start noise must be a non-negative number, got {start_noise!r}")
    start_at_plan(env, plan, start_noise, seed)
    if stop_on_divergence is None:
        rules = ctrl.stop_rules(divergence_threshold_m)
    else:
        rules = StopRules(fall="stop", base_error_m=divergence_threshold_m if stop_on_divergence else None)
    warnings0 = env.mujoco_warnings()
    run = simulate(env, ctrl, n, rules, reference_base=X_ref[:, base], base_dofs=base, t0=float(t[0]))
    described = ctrl.describe()  # once: MPC's timing percentiles are computed in it
    stop_meta = run.stop_meta(float(t[0]), dt)
    stop_meta.pop("fell_at_s")
    sim = run.recorder.trajectory(controller=controller, plan_contact=plan.meta.get("contact"),
                                  plan_scheme=plan.meta.get("scheme"),
                                  mujoco_warnings=env.mujoco_warnings() - warnings0,
                                  controller_info=described, **stop_meta)
    sim_s = run.wall_s
    met = M.rollout_metrics(sim, robot, goal, plan, divergence_threshold_m=divergence_threshold_m)
    out = {"plan": plan_name, "controller": controller, "sim_contact": sim_contact}
    out.update({k: met[k] for k in M.JSON_KEYS if k in met})
    out.update({k: v for k, v in met.items() if k not in out})
    out.update({"robot": robot, "plan_contact": plan.meta.get("contact"), "plan_scheme": plan.meta.get("scheme"),
                "steps": len(sim.t) - 1, "sim_time_s": sim.duration, "wall_time_s": sim_s,
                "prepare_time_s": prepare_s, "real_time_factor": (sim.duration / sim_s) if sim_s > 0 else None,
                "stop_rule": "base_error" if rules.base_error_m is not None else "fall",
                "environment": environment()})
    out.update({k: described.get(k) for k in TIMING_KEYS})
    if controller == "mpc":  # which settings made the figures
        out.update(mpc_preset=described.get("preset"), mpc_horizon_s=described.get("horizon_s"))
    return ReplayResult(sim_trajectory=sim, metrics=out, info={"controller": described})


def interval_defects(plan: Trajectory, sim_contact: str = "mujoco", env=None) -> dict:
    """One-interval shooting error of the plan in a simulator variant (no feedback, no
    accumulation): for every plan interval k the simulation restarts *at the plan's node* x_k,
    applies the planned control over the interval (steps of dt) and is compared with the plan at
    the interval's end. This separates the model mismatch of one interval from the open-loop
    instability that amplifies it over a full replay.

    Returns ``interval_base_defect_rms_m``, ``interval_base_defect_max_m`` (base position, m) and
    ``interval_state_defect_rms`` (‖Δ(q, v)‖, mixed units), RMS/max over the intervals.
    """
    robot = check_plan(plan)
    if env is None:
        env = make_env(robot, sim_contact, goal=plan.meta.get("goal"), task=plan.meta.get("task"))
    base = M.kinematics(robot).base_dofs
    lo, hi = env.model.actuator_ctrlrange.T.copy()
    dt = env.dt
    eb, ex = [], []
    for k in range(plan.N - 1):
        n = max(1, int(round((plan.t[k + 1] - plan.t[k]) / dt)))
        ts = plan.t[k] + np.arange(n) * dt
        _, _, us = plan.sample(ts)
        env.reset(seed=0)
        env.set_state(plan.q[k], plan.v[k])
        for j in range(n):
            env.step(np.clip(us[j], lo, hi))
        qe, ve, _ = plan.sample(plan.t[k] + n * dt)
        eb.append(float(np.linalg.norm(env.data.qpos[base] - qe[0, base])))
        ex.append(float(np.linalg.norm(np.concatenate((env.data.qpos - qe[0], env.data.qvel - ve[0])))))
    eb, ex = np.array(eb), np.array(ex)
    return {"interval_base_defect_rms_m": float(np.sqrt(np.mean(eb**2))),
            "interval_base_defect_max_m": float(eb.max()),
            "interval_state_defect_rms": float(np.sqrt(np.mean(ex**2)))}
