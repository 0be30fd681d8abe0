"""The simulator side of a replay: one environment per (robot, variant), stepped one MuJoCo
timestep at a time, its contact forces read out, recorded as a :class:`Trajectory`, and
linearised for TVLQR.

Everything goes through the Gymnasium environment of :mod:`envs` (``frame_skip = 1``: one
``env.step`` is one MJCF timestep, 2 ms; the external-force variants split it into
``env.substeps`` physics steps themselves). Shapes: state ``x = (qpos, qvel)`` (2 nv,), control
``u`` (nu,) in MuJoCo ``ctrl`` order. Units SI.
"""
from __future__ import annotations

import mujoco
import numpy as np

import assets
import envs
from trajopt.trajectory import Trajectory

#: Finite-difference step of the linearisation (``mjd_transitionFD`` and our own FD), in the
#: units of each state / control entry.
FD_EPS = 1e-6


def make_env(robot: str, sim_contact: str = "mujoco", goal=None, render: bool = False,
             substeps: int | None = None, frame_skip: int | None = 1, reset_noise_scale: float | None = 0.0,
             **kw):
    """The one env factory of replays and evaluations: the unwrapped environment of ``robot``
    with no fall termination (the rollout's stop rules detect falls).

    ``frame_skip``: 1 (default: one step is one MJCF timestep, 2 ms, as plan replay needs) or
    None for the registration's control period (0.01 s, as policies act). ``reset_noise_scale``:
    0 (default) or None for the env's own reset noise. ``substeps`` (external-force variants
    only) overrides the variant's own number of physics steps per step, keeping the step
    length (see :func:`set_substeps`)."""
    import gymnasium as gym

    if robot not in envs.ENV_IDS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {', '.join(envs.ENV_IDS)}")
    if sim_contact not in envs.SIM_CONTACTS:
        raise ValueError(f"unknown sim contact {sim_contact!r}; allowed: {', '.join(envs.SIM_CONTACTS)}")
    if render:
        kw.setdefault("render_mode", "rgb_array")
    if frame_skip is not None:
        kw["frame_skip"] = frame_skip
    if reset_noise_scale is not None:
        kw["reset_noise_scale"] = reset_noise_scale
    env = gym.make(envs.ENV_IDS[robot], sim_contact=sim_contact, goal=goal, terminate_when_fallen=False,
                   disable_env_checker=True, **kw)
    env = env.unwrapped
    if substeps is not None:
        set_substeps(env, substeps)
    env.reset(seed=0)
    return env


def set_substeps(env, n: int) -> None:
    """Run an external-force variant with ``n`` physics steps per env step (same env dt).

    Work-around for the substep rule of ``envs.contact_variants._ExternalGround``: it sizes
    the explicit tanh-friction damper (slope μ λ_n / υ̂) for the *static* stance load (weight /
    number of feet), but a hop lands with λ_n ≈ 10 × the weight, where c·h/m exceeds 2 and the
    foot's tangential velocity flips sign every physics step (chatter; the step map then has
    spurious eigenvalues up to ≈ 2). More substeps make that stable. Only touches the
    variant's own bookkeeping (``substeps``, ``opt.timestep``, ``_nphys``)."""
    if not env.contact.external:
        raise ValueError(f"substeps applies to the external-force variants only, not {env.sim_contact!r}")
    if int(n) != n or n < 1:
        raise ValueError(f"substeps must be a positive integer, got {n!r}")
    h = env.model.opt.timestep * env.substeps  # the MJCF timestep
    env.substeps = env.contact.substeps = int(n)
    env.model.opt.timestep = h / int(n)
    env._nphys = env.frame_skip * int(n)


def checked_step(env, u, warnings0: int):
    """One ``env.step(u)``; returns (its outputs, stop reason or None): ``mujoco_warning`` when
    MuJoCo raised a warning since the count ``warnings0``, ``nan`` when the state is not finite."""
    out = env.step(u)
    if env.mujoco_warnings() > warnings0:
        return out, "mujoco_warning"
    if not (np.all(np.isfinite(env.data.qpos)) and np.all(np.isfinite(env.data.qvel))):
        return out, "nan"
    return out, None


def state(env) -> np.ndarray:
    """(2 nv,) current (qpos, qvel)."""
    return np.concatenate((env.data.qpos, env.data.qvel))


# --------------------------------------------------------------------------- contact forces
def _foot_geoms(model) -> np.ndarray:
    from envs.contact_variants import foot_geom_ids

    return foot_geom_ids(model)


def contact_forces(env) -> np.ndarray:
    """(n_feet, 3) ground force on each foot, world frame, N, of the last physics step.

    MuJoCo variants: the sum over ``data.contact`` of the contacts of each foot geom
    (``mj_contactForce`` turned into the world frame, signed as the force *on* the foot);
    external variants: the force the variant applied (``env.contact.last_force``).
    """
    if env.contact.external:
        return np.array(env.contact.last_force, dtype=float)
    m, d = env.model, env.data
    geoms = getattr(env, "_validate_foot_geoms", None)
    if geoms is None:
        geoms = env._validate_foot_geoms = _foot_geoms(m).tolist()
    out = np.zeros((len(geoms), 3))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        if g1 in geoms:
            k, sign = geoms.index(g1), -1.0
        elif g2 in geoms:
            k, sign = geoms.index(g2), 1.0
        else:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        frame = c.frame.reshape(3, 3)  # rows: normal (geom1 → geom2), tangent 1, tangent 2
        out[k] += sign * (frame.T @ f6[:3])
    return out


def external_generalised_force(env) -> np.ndarray:
    """(nv,) every generalised force beyond MuJoCo's smooth dynamics in the last step:
    constraint forces (contacts, joint limits) + ``qfrc_applied`` + the external variant's
    ``xfrc_applied`` mapped through the body Jacobians."""
    m, d = env.model, env.data
    f = d.qfrc_constraint + d.qfrc_applied
    if env.contact.external:
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        for b in np.unique(env.contact.body_ids):
            w = d.xfrc_applied[b]
            if not np.any(w):
                continue
            mujoco.mj_jacBodyCom(m, d, jacp, jacr, int(b))
            f = f + jacp.T @ w[:3] + jacr.T @ w[3:]
    return np.array(f, dtype=float)


# --------------------------------------------------------------------------- recording
class Recorder:
    """Collect a simulated run as a :class:`Trajectory` (usable for policy rollouts too).

    Call :meth:`start` after setting the initial state, then :meth:`step` once per
    ``env.step(u)`` (after it). Sample k holds the state after k steps; ``u[k]`` is the control
    applied from sample k to k+1 (the last one is repeated), ``a[k] = (v[k+1] − v[k]) / dt``
    (the acceleration the integrator applied; last repeated), ``contact_force[k]`` the ground
    force during the step from k (k ≥ 1: of the step that ended at k; sample 0 from the forward
    pass at the start).
    """

    def __init__(self, env, meta: dict | None = None):
        self.env = env
        self.meta = dict(meta or {})
        self.t, self.q, self.v, self.u, self.f, self.fext = [], [], [], [], [], []

    def start(self, t0: float = 0.0) -> None:
        env = self.env
        self.t, self.q, self.v, self.u, self.f, self.fext = [t0], [env.data.qpos.copy()], \
            [env.data.qvel.copy()], [], [contact_forces(env)], [external_generalised_force(env)]

    def step(self, u: np.ndarray) -> None:
        env = self.env
        self.u.append(np.array(u, dtype=float))
        self.t.append(self.t[0] + len(self.u) * env.dt)
        self.q.append(env.data.qpos.copy())
        self.v.append(env.data.qvel.copy())
        self.f.append(contact_forces(env))
        self.fext.append(external_generalised_force(env))

    def drop_last(self) -> None:
        """Forget the last step (its state is invalid, e.g. MuJoCo reset it after a warning)."""
        for seq in (self.u, self.t, self.q, self.v, self.f, self.fext):
            seq.pop()

    def __len__(self) -> int:
        return len(self.t)

    def trajectory(self, **meta) -> Trajectory:
        """The recorded samples as a Trajectory (scheme ``recorded``: linear interpolation)."""
        env = self.env
        if len(self.t) < 2:
            # a run that stopped at its very first step: repeat the initial sample so that the
            # Trajectory type (≥ 2 nodes) still holds it
            self.u.append(np.zeros(env.model.nu))
            self.t.append(self.t[0] + env.dt)
            for seq in (self.q, self.v, self.f, self.fext):
                seq.append(seq[-1].copy())
        t = np.array(self.t)
        q, v = np.array(self.q), np.array(self.v)
        u = np.array(self.u + [self.u[-1]])
        a = np.diff(v, axis=0) / np.diff(t)[:, None]
        a = np.vstack([a, a[-1:]])
        task = env.task
        info = {"robot": env.robot, "task": task.name, "goal": env.goal.tolist(),
                "goal_dofs": list(task.goal_dofs), "x_goal": task.goal_state(env.goal).tolist(),
                "scheme": "recorded", "contact": f"sim:{env.sim_contact}", "sim_contact": env.sim_contact,
                "dt": env.dt, "mjcf_sha256": assets.mjcf_sha256(env.robot, task.scene),
                "joint_names": [env.model.joint(i).name for i in range(env.model.njnt)],
                "actuator_names": [env.model.actuator(i).name for i in range(env.model.nu)],
                "contact_sites": [env.model.site(s).name for s in env.contact.site_ids],
                "mujoco_warnings": env.mujoco_warnings()}
        info.update(self.meta)
        info.update(meta)
        return Trajectory(t=t, q=q, v=v, a=a, u=u, contact_force=np.array(self.f),
                          qfrc_external=np.array(self.fext), meta=info)


# --------------------------------------------------------------------------- linearisation
class Linearizer:
    """Discrete-time Jacobians ``A = ∂x⁺/∂x`` (2nv, 2nv) and ``B = ∂x⁺/∂u`` (2nv, nu) of one
    ``env.step`` (one MJCF timestep) of this environment's simulator model.

    * MuJoCo variants: ``mujoco.mjd_transitionFD(m, d, eps, centred, A, B, None, None)`` — MuJoCo's
      own finite-difference linearisation, contact solver included.
    * External-force variants (``smooth``, ``spring_damper``): MuJoCo does not see forces written
      into ``xfrc_applied``/``qfrc_applied`` as functions of the state, so ``mjd_transitionFD``
      would linearise a robot without ground. Instead the *whole* env step (``substeps`` ×
      ``mj_step1`` / ``contact.apply`` / ``mj_step2``) is differenced here with the same centred
      scheme and step ``FD_EPS``. (On a MuJoCo variant the two agree to ~1e-6: tested.)
      ``native=True`` runs these differences in C (validate.controllers.native.NativeExternal,
      3-4× faster, equal to the Python loop here: tested) where the C laws apply.

    Works on a private ``MjData``; the environment's own data is untouched.
    """

    def __init__(self, env, eps: float = FD_EPS, force_own_fd: bool = False, centred: bool = True,
                 native: bool = False):
        self.env = env
        self.m = env.model
        self.d = mujoco.MjData(self.m)
        self.eps = float(eps)
        #: centred differences (2 (nx + nu) steps) or forward ones (nx + nu + 1 steps: half the
        #: cost, error O(eps) instead of O(eps²); the MPC's choice, mpc.MPCSettings.fd_centred)
        self.centred = bool(centred)
        self.own_fd = bool(force_own_fd or env.contact.external)
        nv, nu = self.m.nv, self.m.nu
        if self.m.na:
            raise ValueError("actuator activation states are not supported by the linearisation")
        self.nx, self.nu = 2 * nv, nu
        #: ``native``: an external variant's differences in C (validate.controllers.native:
        #: the same steps and divisions, ~the same Jacobians to rounding) where supported
        self._ext = None
        if native and env.contact.external:
            from validate.controllers.native import NativeExternal, external_support

            if external_support(env.contact, self.m) is None:
                self._ext = NativeExternal(env.contact, self.m, self.d)
        #: ``native`` on a MuJoCo variant: :meth:`many` calls ``mjd_transitionFD`` from C
        #: (validate.controllers.native.NativeTransitionFD: the same calls, no Python per point)
        self._fd_many = None
        if native and not self.own_fd:
            from validate.controllers.native import NativeTransitionFD

            if NativeTransitionFD.available():
                self._fd_many = NativeTransitionFD(self.m, self.d)
        self._lo, self._hi = self.m.actuator_ctrlrange.T.copy()
        self._limited = self.m.actuator_ctrllimited.astype(bool)

    def _set(self, x, u):
        """The linearisation point: what ``mj_resetData`` + (x, u) would give, writing only what
        a forward pass and ``mjd_transitionFD`` read (time, state, controls, the solver warm
        start, applied forces; this model has no activations, mocap bodies or plugins that the
        MPC changes). ``mj_resetData`` cost 15 µs a call, a fifth of a planar linearisation;
        the Jacobians are bit for bit the same (tests/test_validate.py)."""
        d, nv = self.d, self.m.nv
        d.time = 0.0
        d.qpos[:] = x[:nv]
        d.qvel[:] = x[nv:]
        d.ctrl[:] = u
        d.qacc_warmstart[:] = 0
        d.xfrc_applied[:] = 0
        d.qfrc_applied[:] = 0

    def _step(self, x, u, warm) -> np.ndarray:
        """One env step from (x, u) with the solver warm start ``warm``. Only what a step reads
        is written (qpos, qvel, ctrl, warm start, time; the applied forces are zero from
        :meth:`_set` or rewritten by ``contact.apply``): no ``mj_resetData`` per evaluation."""
        env, m, d, nv = self.env, self.m, self.d, self.m.nv
        d.time = 0.0
        d.qpos[:] = x[:nv]
        d.qvel[:] = x[nv:]
        d.ctrl[:] = u
        d.qacc_warmstart[:] = warm
        step1, step2, apply = mujoco.mj_step1, mujoco.mj_step2, env.contact.apply
        for _ in range(env.substeps):
            step1(m, d)
            apply(m, d)
            step2(m, d)
        out = np.empty(self.nx)
        out[:nv] = d.qpos
        out[nv:] = d.qvel
        return out

    def many(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The linearisations at every row of X (n, nx), U (n, nu): (A (n, nx, nx), B (n, nx, nu)),
        the same as calling this object per row (the C external differences in one call)."""
        if self._ext is not None:
            return self._ext.linearize_many(X, U, self.eps, self.centred)
        if self._fd_many is not None:
            return self._fd_many(X, U, self.eps, self.centred)
        n = X.shape[0]
        A, B = np.empty((n, self.nx, self.nx)), np.empty((n, self.nx, self.nu))
        for k in range(n):
            A[k], B[k] = self(X[k], U[k])
        return A, B

    def __call__(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._ext is not None:  # the C differences, their warm start computed in C as below
            return self._ext.linearize(x, u, self.eps, self.centred)
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        A = np.zeros((self.nx, self.nx))
        B = np.zeros((self.nx, self.nu))
        if not self.own_fd:
            self._set(x, u)
            mujoco.mj_forward(self.m, self.d)
            mujoco.mjd_transitionFD(self.m, self.d, self.eps, self.centred, A, B, None, None)
            return A, B
        self._set(x, u)
        mujoco.mj_forward(self.m, self.d)
        warm = self.d.qacc.copy()
        if self.env.contact.external:  # forward pass with the external force for the warm start
            self.env.contact.apply(self.m, self.d)
            mujoco.mj_forward(self.m, self.d)
            warm = self.d.qacc.copy()
        e = self.eps
        base = None if self.centred else self._step(x, u, warm)
        xp = x.copy()
        for i in range(self.nx):
            xp[i] = x[i] + e
            up = self._step(xp, u, warm)
            if self.centred:
                xp[i] = x[i] - e
                A[:, i] = (up - self._step(xp, u, warm)) / (2 * e)
            else:
                A[:, i] = (up - base) / e
            xp[i] = x[i]
        lo, hi, limited = self._lo, self._hi, self._limited
        for j in range(self.nu):
            du = np.zeros(self.nu)
            du[j] = e
            # as mjd_transitionFD: one-sided at a control limit (MuJoCo clamps ctrl there)
            up = not (limited[j] and u[j] + e > hi[j])
            down = not (limited[j] and u[j] - e < lo[j])
            if not self.centred and up:
                B[:, j] = (self._step(x, u + du, warm) - base) / e
            elif not self.centred:
                B[:, j] = (base - self._step(x, u - du, warm)) / e
            elif up and down:
                B[:, j] = (self._step(x, u + du, warm) - self._step(x, u - du, warm)) / (2 * e)
            elif up:
                B[:, j] = (self._step(x, u + du, warm) - self._step(x, u, warm)) / e
            else:
                B[:, j] = (self._step(x, u, warm) - self._step(x, u - du, warm)) / e
        return A, B
