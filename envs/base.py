"""Shared base of the three ThroughContact environments (a thin ``MujocoEnv`` subclass).

The robot-specific classes (:mod:`envs.planar_hopper`, :mod:`envs.hopper3d`, :mod:`envs.biped`)
only name their robot and fall thresholds and carry the documentation tables; everything else
(reward, observation, contact variants, reset, termination) lives here, once.

Units: m, rad, s, N. State ``x = (qpos, qvel)`` in MuJoCo order (``nq == nv`` for all robots).
"""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv
from gymnasium.spaces import Box

import assets
from assets.tasks import get_task
from envs.contact_variants import SIM_CONTACTS, make_contact

_mj_step = mujoco.mj_step

#: Control period of one ``env.step`` with the default ``frame_skip`` = 5 and the MJCF timestep
#: of 2 ms: 0.01 s (100 Hz).
DEFAULT_FRAME_SKIP = 5


class ThroughContactEnv(MujocoEnv, utils.EzPickle):
    """Reach a goal base position and stand there (the report's task), for one robot.

    Subclasses set :attr:`robot`; the fall rule's thresholds come from the task
    (``Task.min_torso_height``, ``Task.max_tilt``, ``Task.fallen``).

    Reward per step (``dt`` = control period, ``x`` the state *after* the step):

        reward_goal = −(x − x_goal)ᵀ Q (x − x_goal) · dt
        reward_ctrl = −r_effort · Σ_i (u_i / s_i)² · dt
        reward      = reward_goal + reward_ctrl

    with ``Q``, ``x_goal``, ``r_effort`` from :func:`assets.tasks.get_task` (the planner's weights),
    ``u`` the applied control (the action clipped to the control range, as MuJoCo clamps it) and
    ``s_i`` the half-width of actuator i's ``ctrlrange``. ``info`` holds both terms.

    Termination ("fallen"): torso origin height below ``min_torso_height`` or the torso's up axis
    tilted more than ``max_tilt`` from vertical (for hopper3d cos(tilt) = cos(roll)·cos(pitch);
    for the planar robots tilt = |pitch|). Truncation: ``max_episode_steps`` of the registration.
    """

    robot: str = ""

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"]}

    def __init__(
        self,
        goal=None,
        frame_skip: int = DEFAULT_FRAME_SKIP,
        sim_contact: str = "mujoco",
        reset_noise_scale: float = 5e-3,
        initial_height: float | None = None,
        xml_file: str | None = None,
        terminate_when_fallen: bool = True,
        camera_name: str | None = "track",
        width: int = 480,
        height: int = 480,
        task: str | None = None,
        **kwargs,
    ):
        utils.EzPickle.__init__(self, goal, frame_skip, sim_contact, reset_noise_scale,
                                initial_height, xml_file, terminate_when_fallen, camera_name,
                                width, height, task, **kwargs)
        self.task = get_task(self.robot, task)
        if sim_contact not in SIM_CONTACTS:
            raise ValueError(f"unknown sim_contact {sim_contact!r}; allowed: {', '.join(SIM_CONTACTS)}")
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise ValueError(f"frame_skip must be a positive integer, got {frame_skip!r}")
        if not (np.isfinite(reset_noise_scale) and reset_noise_scale >= 0):
            raise ValueError(f"reset_noise_scale must be >= 0, got {reset_noise_scale!r}")
        self.sim_contact = sim_contact
        self.goal = self.task.check_goal(goal)
        self._reset_noise_scale = float(reset_noise_scale)
        self.task.initial_state(initial_height)  # validates the height (ValueError)
        self._initial_height = initial_height
        self._terminate_when_fallen = bool(terminate_when_fallen)
        path = Path(assets.mjcf_path(self.robot, self.task.scene) if xml_file is None else xml_file).expanduser()
        if not path.is_file():
            raise ValueError(f"xml_file {str(path)!r} does not exist")

        MujocoEnv.__init__(self, str(path.resolve()), int(frame_skip), observation_space=None,
                           camera_name=camera_name, width=width, height=height, **kwargs)

        if self.model.nq != self.model.nv or self.model.nq != self.task.nq:
            raise ValueError(f"{path} does not match robot {self.robot!r} (nq={self.model.nq})")
        self.metadata = {"render_modes": ["human", "rgb_array", "depth_array"],
                         "render_fps": int(round(1.0 / self.dt))}
        nq, nv, ng = self.model.nq, self.model.nv, len(self.task.goal_dofs)
        self.observation_space = Box(-np.inf, np.inf, shape=(nq + nv + ng,), dtype=np.float64)
        self.observation_structure = {"qpos": nq, "qvel": nv, "goal_offset": ng}

        # Cached for the hot path: goal state, weights, control scaling, dof indices.
        self._x_goal = self.task.goal_state(self.goal)
        self._Q = self.task.Q()
        self._sqrt_Q = np.sqrt(self._Q)
        self._r_effort = float(self.task.r_effort)
        self._dt = self.dt
        self._r_effort_dt = self._r_effort * self._dt
        lo, hi = self.model.actuator_ctrlrange.T.copy()
        self._ctrl_lo, self._ctrl_hi = lo, hi
        self._inv_scale = 2.0 / (hi - lo)
        self._goal_dofs = list(self.task.goal_dofs)
        #: (observation index, qpos index) pairs: obs[j] = goal − qpos[dof]
        self._goal_obs = [(nq + nv + k, dof) for k, dof in enumerate(self._goal_dofs)]
        self.min_torso_height, self.max_tilt = self.task.min_torso_height, self.task.max_tilt
        self._ushape = (self.model.nu,)
        self._urange = range(self.model.nu)
        self._ctrl_lo_l, self._ctrl_hi_l = lo.tolist(), hi.tolist()
        self._inv_scale_l = self._inv_scale.tolist()
        self._nstate = nq + nv
        # goal state and sqrt(Q) padded with zeros over the goal-offset entries of the obs
        self._x_goal_obs = np.concatenate((self._x_goal, np.zeros(ng)))
        self._sqrt_Q_obs = np.concatenate((self._sqrt_Q, np.zeros(ng)))
        self._obs_parts = (self._qpos, self._qvel, self.goal)
        self._err = np.zeros(nq + nv + ng)  # scratch for the goal cost
        self._plain_mujoco = not self.contact.external
        self._nphys = self.frame_skip * self.substeps

    # ------------------------------------------------------------------ simulation
    def _initialize_simulation(self):
        model, data = super()._initialize_simulation()
        self.contact = make_contact(self.sim_contact, model)
        #: physics steps per ``frame_skip`` unit (the smooth model's stiff friction needs 0.25 ms)
        self.substeps = self.contact.substeps
        # cached views into the (fixed) MjData buffers for the hot path
        self._qpos, self._qvel, self._ctrl = data.qpos, data.qvel, data.ctrl
        return model, data

    @property
    def dt(self) -> float:
        """Control period, s: timestep × frame_skip × substeps (0.01 s by default)."""
        return self.model.opt.timestep * self.frame_skip * self.substeps

    def do_simulation(self, ctrl, n_frames) -> None:
        """Apply ``ctrl`` and advance ``n_frames × substeps`` physics steps. MuJoCo variants use
        one ``mj_step(nstep=…)`` call; external-force variants step one ``mj_step1`` /
        ``apply`` / ``mj_step2`` at a time so their force is updated at every physics step.
        (Unlike gymnasium's default, ``mj_rnePostConstraint`` is not called: no observation
        here needs ``cacc``/``cfrc_*``.)"""
        m, d = self.model, self.data
        d.ctrl[:] = ctrl
        n = n_frames * self.substeps
        if self.contact.external:
            apply = self.contact.apply
            for _ in range(n):
                mujoco.mj_step1(m, d)
                apply(m, d)
                mujoco.mj_step2(m, d)
        else:
            mujoco.mj_step(m, d, n)

    def set_state(self, qpos, qvel):
        """Set ``qpos`` (nq,) and ``qvel`` (nv,) and recompute kinematics (for replay)."""
        qpos = np.asarray(qpos, dtype=float)
        qvel = np.asarray(qvel, dtype=float)
        if qpos.shape != (self.model.nq,) or qvel.shape != (self.model.nv,):
            raise ValueError(f"set_state needs qpos of shape ({self.model.nq},) and qvel of shape "
                             f"({self.model.nv},), got {qpos.shape} and {qvel.shape}")
        if not (np.all(np.isfinite(qpos)) and np.all(np.isfinite(qvel))):
            raise ValueError("set_state needs finite qpos and qvel")
        super().set_state(qpos, qvel)

    def mujoco_warnings(self) -> int:
        """Total MuJoCo warnings raised since the last reset (sum of ``data.warning[i].number``)."""
        return int(sum(self.data.warning[i].number for i in range(len(self.data.warning))))

    # ------------------------------------------------------------------ gym API
    def _get_obs(self) -> np.ndarray:
        obs = np.concatenate((self.data.qpos, self.data.qvel, self.goal))
        for j, dof in self._goal_obs:
            obs[j] -= obs[dof]
        return obs

    def fallen(self) -> bool:
        """The task's fall rule (``Task.fallen``) on the current state."""
        return self.task.fallen(self.data.qpos)

    def step(self, action):
        # Hot path (benchmarks/bench_env.py). The control vectors are tiny (2-4 entries), so
        # clipping and the effort are done on Python floats (3x faster than numpy calls here);
        # the plain MuJoCo variants step inline (same as do_simulation(u, frame_skip)).
        if getattr(action, "shape", None) != self._ushape:
            a = np.asarray(action, dtype=np.float64)
            if a.shape != self._ushape:
                raise ValueError(f"action must have shape {self._ushape}, got {a.shape}")
            action = a
        u = action.tolist()
        lo, hi, inv = self._ctrl_lo_l, self._ctrl_hi_l, self._inv_scale_l
        effort = 0.0
        clipped = False
        for i in self._urange:
            x = u[i]
            if x < lo[i]:
                x = u[i] = lo[i]
                clipped = True
            elif x > hi[i]:
                x = u[i] = hi[i]
                clipped = True
            x *= inv[i]
            effort += x * x
        if effort != effort:  # NaN survives the clipping (comparisons are False); ±inf is clipped
            raise ValueError(f"action must not contain NaN, got {action.tolist()}; "
                             f"allowed range per actuator: {self.model.actuator_ctrlrange.tolist()}")
        if not clipped:
            u = action  # array copy into ctrl is cheaper than list conversion
        if self._plain_mujoco:
            self._ctrl[:] = u
            _mj_step(self.model, self.data, self._nphys)
        else:
            self.do_simulation(u, self.frame_skip)
        qpos = self._qpos
        obs = np.concatenate(self._obs_parts)
        for j, dof in self._goal_obs:
            obs[j] -= qpos[dof]
        e = self._err
        np.subtract(obs, self._x_goal_obs, out=e)
        np.multiply(e, self._sqrt_Q_obs, out=e)
        goal_cost = float(e.dot(e))
        reward_goal = -goal_cost * self._dt
        reward_ctrl = -self._r_effort_dt * effort
        fallen = bool(self.task.fallen(qpos))
        info = {
            "reward_goal": reward_goal,
            "reward_ctrl": reward_ctrl,
            "goal_cost": goal_cost,
            "effort": effort,
            "fallen": fallen,
        }
        if self.render_mode == "human":
            self.render()
        return obs, reward_goal + reward_ctrl, fallen and self._terminate_when_fallen, False, info

    def reset_model(self) -> np.ndarray:
        q0, v0 = self.task.initial_state(self._initial_height)
        s = self._reset_noise_scale
        if s > 0:
            q0 = q0 + self.np_random.uniform(-s, s, size=self.model.nq)
            v0 = v0 + self.np_random.uniform(-s, s, size=self.model.nv)
        self.set_state(q0, v0)
        return self._get_obs()

    def reset(self, *, seed=None, options=None):
        """Reset; ``options={"goal": [...]}`` changes the goal from this episode on."""
        if options and "goal" in options:
            self.goal = self.task.check_goal(options["goal"])
            self._x_goal = self.task.goal_state(self.goal)
            self._x_goal_obs[:self._nstate] = self._x_goal
            self._obs_parts = (self._qpos, self._qvel, self.goal)
        return super().reset(seed=seed, options=options)

    def _get_reset_info(self):
        return {"goal": self.goal.copy(), "sim_contact": self.sim_contact}
