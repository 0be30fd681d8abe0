"""The planner's model of a robot, generated from its MJCF (docs/ARCHITECTURE.md, rule 1).

``RobotModel("planar_hopper")`` compiles the MJCF with MuJoCo and builds CasADi SX
functions that equal MuJoCo's smooth dynamics term by term:

=====================  ==============================  ============================
function               MuJoCo counterpart              shape
=====================  ==============================  ============================
``M(q)``               ``mj_fullM``                    (nv, nv)
``bias(q, v)``         ``qfrc_bias``                   (nv,)
``passive(q, v)``      ``qfrc_passive``                (nv,)
``actuator(q, v, u)``  ``qfrc_actuator``               (nv,)
``site_pos(q)``        ``site_xpos`` of contact sites  (3 nc,) stacked per site
``site_jac(q)``        ``mj_jacSite`` (translational)  (3 nc, nv)
=====================  ==============================  ============================

Dynamics (report, "Dynamics of legged robots"): ``M(q) a + bias = passive + actuator + f_ext``
(``forward_dynamics`` and ``inverse_residual`` use the actuator force without MuJoCo's
ctrl/force clamps, which agree inside ``ctrlrange``, where the planner keeps u)
with ``f_ext`` every generalised force the planner adds (ground contact ``J_cᵀ λ``, the
smooth mechanical stop). ``forward_dynamics`` solves it for ``a`` by a Cholesky
factorisation of ``M`` (no symbolic inverse); ``inverse_residual`` is the implicit form
the report's backward-Euler derivation uses.

Units: SI (m, rad, kg, s, N, N m).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import casadi as ca
import mujoco
import numpy as np

import assets
from assets.terrain import Terrain
from assets.mjcf_spec import MJCFConventionError, custom_numeric, custom_text, foot_sites
from trajopt.rigid_body import RigidBodyTree, UnsupportedModelError


@dataclass(frozen=True)
class ContactSite:
    """A point foot: site ``name`` at the centre of a sphere of ``radius`` (m).

    The signed distance to the floor (z = 0) is ``Φ(q) = z_site(q) − radius``; ``mu`` is
    the friction coefficient MuJoCo uses for the foot–floor pair (the larger of the two).
    """

    name: str
    site_id: int
    radius: float
    mu: float


@dataclass(frozen=True)
class StopJoint:
    """A mechanical stop at both ends of a joint's range (report, "Joint limits").

    ``k`` (N/m) and ``b`` (N s/m) are the stop's spring and damper, ``kappa`` (1/m) the
    sharpness of the report's tanh blend.
    """

    name: str
    dof: int
    lower: float
    upper: float
    k: float
    b: float
    kappa: float


def _custom_numeric(m: mujoco.MjModel, name: str, size: int) -> np.ndarray | None:
    try:
        return custom_numeric(m, name, size)
    except MJCFConventionError as exc:
        raise UnsupportedModelError(str(exc)) from None


class RobotModel:
    """CasADi model of one MJCF robot.

    Args:
        mjcf: a robot name (``planar_hopper``, ``hopper3d``, ``biped``) or a path to an MJCF.
        scene: with a robot name, a task scene of its folder (``Task.scene``, e.g.
            ``terrain/scene_step.xml``); its ground is :attr:`terrain`.
    """

    def __init__(self, mjcf: str | Path, scene: str | None = None):
        self.scene = scene
        if isinstance(mjcf, str) and mjcf in assets.ROBOTS:
            self.robot = mjcf
            path = assets.mjcf_path(mjcf, scene)
        elif scene is not None:
            raise ValueError("a scene needs a robot name, not an MJCF path")
        else:
            path = Path(mjcf).resolve()
            if not path.is_file():
                raise ValueError(f"MJCF file {str(mjcf)!r} not found; give a path or one of: {', '.join(assets.ROBOTS)}")
            self.robot = path.parent.name if path.parent.name in assets.ROBOTS else path.stem
        self.path = path
        self.mj = mujoco.MjModel.from_xml_path(str(path))
        #: the ground: flat floor, or floor plus boxes (assets.terrain; contact gaps and frames)
        self.terrain = Terrain.from_model(self.mj) if self.robot in assets.ROBOTS else Terrain()
        self.tree = RigidBodyTree(self.mj)
        self._check_actuators()
        m = self.mj
        self.nq, self.nv, self.nu = m.nq, m.nv, m.nu
        self.nx = 2 * self.nv
        self.joint_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        self.actuator_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(m.nu)]
        self.ctrl_lower = np.where(m.actuator_ctrllimited, m.actuator_ctrlrange[:, 0], -np.inf)
        self.ctrl_upper = np.where(m.actuator_ctrllimited, m.actuator_ctrlrange[:, 1], np.inf)
        self.joint_lower = np.where(m.jnt_limited, m.jnt_range[:, 0], -np.inf)
        self.joint_upper = np.where(m.jnt_limited, m.jnt_range[:, 1], np.inf)
        self.contacts = self._find_contacts()
        self.nc = len(self.contacts)
        self.stops = self._find_stops()
        soft = _custom_numeric(m, "soft_contact", 3)
        self.soft_params = None if soft is None else {"f0": soft[0], "kappa": soft[1], "upsilon_hat": soft[2]}
        damping = _custom_numeric(m, "soft_contact_damping", 1)
        if self.soft_params is not None and damping is not None:
            self.soft_params["dissipation"] = float(damping[0])
        self.rebuild()

    @classmethod
    def for_plan(cls, meta: dict) -> "RobotModel":
        """The model a plan was made for: its robot in its task's scene (plan ``meta``)."""
        from assets.tasks import task_scene

        return cls(meta["robot"], scene=task_scene(meta["robot"], meta.get("task")))

    @cached_property
    def mjcf_sha256(self) -> str | None:
        """sha256 of the robot's MJCF files (``assets.mjcf_sha256``); None for a foreign MJCF."""
        return assets.mjcf_sha256(self.robot, self.scene) if self.robot in assets.ROBOTS else None

    @cached_property
    def tangent_axes(self) -> tuple[int, ...]:
        """World axes along which a foot can move: (0,) for planar robots (x), (0, 1) in 3D."""
        rng = np.random.default_rng(0)
        J = np.asarray(self.site_jac(rng.uniform(-1, 1, self.nq)))
        moves_y = self.nc > 0 and np.any(np.abs(J[1::3]) > 1e-12)
        return (0, 1) if moves_y else (0,)

    @cached_property
    def weight(self) -> float:
        """Total weight m g of the robot, N: the scale of contact forces and of the dynamics
        residual in the NLP (standard gravity 9.81 m/s² where the model has none)."""
        g = float(np.linalg.norm(self.mj.opt.gravity)) or 9.81
        return float(np.sum(self.mj.body_mass) * g)

    # ------------------------------------------------------------------ model reading
    def _check_actuators(self) -> None:
        m = self.mj
        for a in range(m.nu):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"
            if int(m.actuator_trntype[a]) != mujoco.mjtTrn.mjTRN_JOINT:
                raise UnsupportedModelError(f"actuator {name!r}: only joint transmissions are supported")
            if int(m.actuator_dyntype[a]) != mujoco.mjtDyn.mjDYN_NONE:
                raise UnsupportedModelError(f"actuator {name!r}: activation dynamics are not supported (dyntype none only)")
            if int(m.actuator_gaintype[a]) != mujoco.mjtGain.mjGAIN_FIXED:
                raise UnsupportedModelError(f"actuator {name!r}: only fixed gains are supported")
            if int(m.actuator_biastype[a]) not in (int(mujoco.mjtBias.mjBIAS_NONE), int(mujoco.mjtBias.mjBIAS_AFFINE)):
                raise UnsupportedModelError(f"actuator {name!r}: only none/affine bias is supported")

    def _find_contacts(self) -> list[ContactSite]:
        """The contact sites of ``assets.mjcf_spec.foot_sites`` (its rules for names and friction)."""
        try:
            return [ContactSite(f.name, f.site_id, f.radius, f.mu) for f in foot_sites(self.mj)]
        except MJCFConventionError as exc:
            raise UnsupportedModelError(str(exc)) from None

    def _find_stops(self) -> list[StopJoint]:
        m = self.mj
        names = (custom_text(m, "stop_joints") or "").split()
        if not names:
            return []
        blend = _custom_numeric(m, "stop_blend", 1)
        spring = _custom_numeric(m, "stop_spring", 2)
        if blend is None or spring is None:
            raise UnsupportedModelError("stop_joints needs the custom numerics stop_blend (1) and stop_spring (2)")
        stops = []
        for name in names:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0 or not m.jnt_limited[j]:
                raise UnsupportedModelError(f"stop joint {name!r} must be a limited joint of the model")
            stops.append(StopJoint(name, int(m.jnt_dofadr[j]), float(m.jnt_range[j, 0]), float(m.jnt_range[j, 1]),
                                   float(spring[0]), float(spring[1]), float(blend[0])))
        return stops

    # ------------------------------------------------------------------ expressions
    def passive_expr(self, q, v):
        """MuJoCo's ``qfrc_passive`` for joint springs and dampers, (nv,)."""
        m = self.mj
        out = []
        for d in range(self.nv):
            j = m.dof_jntid[d]
            f = -m.dof_damping[d] * v[d]
            if m.jnt_stiffness[j] != 0:
                f = f - m.jnt_stiffness[j] * (q[d] - m.qpos_spring[m.jnt_qposadr[j]])
            out.append(f)
        return ca.vertcat(*out)

    def actuator_expr(self, q, v, u, clamp: bool = True):
        """MuJoCo's ``qfrc_actuator``, (nv,): ``gear · (gain·ctrl + b0 + b1·length + b2·velocity)``.

        With ``clamp`` ctrl is clamped to ``ctrlrange`` and the force to ``forcerange`` where
        the MJCF limits them, as MuJoCo does. The planner's dynamics use ``clamp=False``: the
        NLP bounds u to ctrlrange anyway, and the clamp's kink at the bound would spoil the
        derivatives exactly where bang-bang controls sit.
        """
        m = self.mj
        out = [0] * self.nv
        for a in range(self.nu):
            d = m.jnt_dofadr[m.actuator_trnid[a, 0]]
            gear = m.actuator_gear[a, 0]
            ctrl = u[a]
            if clamp and m.actuator_ctrllimited[a]:
                ctrl = ca.fmin(ca.fmax(ctrl, m.actuator_ctrlrange[a, 0]), m.actuator_ctrlrange[a, 1])
            force = m.actuator_gainprm[a, 0] * ctrl
            if int(m.actuator_biastype[a]) == mujoco.mjtBias.mjBIAS_AFFINE:
                b = m.actuator_biasprm[a]
                force = force + b[0] + b[1] * gear * q[d] + b[2] * gear * v[d]
            if clamp and m.actuator_forcelimited[a]:
                force = ca.fmin(ca.fmax(force, m.actuator_forcerange[a, 0]), m.actuator_forcerange[a, 1])
            out[d] = out[d] + gear * force
        return ca.vertcat(*out)

    def stop_expr(self, q, v):
        """Generalised force of the smooth mechanical stops, (nv,) (report, "Joint limits").

        The report blends the spring force f1 and the stop force f2 as
        ``F = f1 + (1 + tanh(κ r_Δ))/2 · (f2 − f1)``; the spring (the series-elastic
        actuator) is already in ``actuator``, so only the blended difference is added here:
        ``σ(Δ) · (−k Δ − b ṙ)`` with ``Δ`` the overshoot beyond each end of the range and
        ``σ = (1 + tanh(κ Δ))/2``.
        """
        out = [0] * self.nv
        for s in self.stops:
            r, rd = q[s.dof], v[s.dof]
            over_upper = r - s.upper
            over_lower = s.lower - r
            f = 0.5 * (1 + ca.tanh(s.kappa * over_upper)) * (-s.k * over_upper - s.b * rd)
            f = f + 0.5 * (1 + ca.tanh(s.kappa * over_lower)) * (s.k * over_lower - s.b * rd)
            out[s.dof] = out[s.dof] + f
        return ca.vertcat(*out)

    def rebuild(self) -> None:
        """(Re)generate the CasADi functions from ``self.mj`` (call after editing the MjModel)."""
        q = ca.SX.sym("q", self.nq)
        v = ca.SX.sym("v", self.nv)
        u = ca.SX.sym("u", self.nu)
        f_ext = ca.SX.sym("f_ext", self.nv)
        a = ca.SX.sym("a", self.nv)
        kin = self.tree.kinematics(q)
        M = self.tree.mass_matrix(q, kin)
        bias = self.tree.bias(q, v, kin)
        passive = self.passive_expr(q, v)
        act = self.actuator_expr(q, v, u)
        act_smooth = self.actuator_expr(q, v, u, clamp=False)
        pos = [kin.p[self.mj.site_bodyid[c.site_id]] + kin.R[self.mj.site_bodyid[c.site_id]] @ ca.DM(self.mj.site_pos[c.site_id])
               for c in self.contacts]
        site_pos = ca.vertcat(*pos) if pos else ca.SX.zeros(0)
        site_jac = ca.jacobian(site_pos, q) if pos else ca.SX.zeros(0, self.nv)
        com = self.tree.center_of_mass(q, kin)
        rhs = passive + act_smooth + f_ext - bias
        acc = cholesky_solve(M, rhs)
        self.M = ca.Function("M", [q], [M], ["q"], ["M"])
        self.bias = ca.Function("bias", [q, v], [bias], ["q", "v"], ["bias"])
        self.passive = ca.Function("passive", [q, v], [passive], ["q", "v"], ["passive"])
        self.actuator = ca.Function("actuator", [q, v, u], [act], ["q", "v", "u"], ["actuator"])
        self.stop = ca.Function("stop", [q, v], [self.stop_expr(q, v)], ["q", "v"], ["stop"])
        self.site_pos = ca.Function("site_pos", [q], [site_pos], ["q"], ["p"])
        self.site_jac = ca.Function("site_jac", [q], [site_jac], ["q"], ["J"])
        self.site_vel = ca.Function("site_vel", [q, v], [site_jac @ v], ["q", "v"], ["pdot"])
        self.com = ca.Function("com", [q], [com], ["q"], ["com"])
        self.forward_dynamics = ca.Function("forward_dynamics", [q, v, u, f_ext], [acc],
                                            ["q", "v", "u", "f_ext"], ["a"])
        inverse = self.tree.inverse_dynamics_local(q, v, a)  # = M a + bias, by body-local RNEA
        self.inverse_residual = ca.Function("inverse_residual", [q, v, a, u, f_ext],
                                            [inverse - passive - act_smooth - f_ext],
                                            ["q", "v", "a", "u", "f_ext"], ["residual"])
        kinetic = 0.5 * ca.dot(v, M @ v)
        self.energy = ca.Function("energy", [q, v], [kinetic + self.tree.potential_energy(q, kin)], ["q", "v"], ["E"])

    # ------------------------------------------------------------------ numeric helpers
    def foot_heights(self, q) -> np.ndarray:
        """(nc,) signed distance Φ of each foot sphere to the ground at numeric q, m."""
        p = np.asarray(self.site_pos(q)).reshape(self.nc, 3)
        r = np.array([c.radius for c in self.contacts])
        if self.terrain.flat:
            return p[:, 2] - r
        return np.array([self.terrain.distance(pc) for pc in p]) - r


def cholesky_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """Solve ``A x = b`` for a symmetric positive definite SX matrix by an unrolled
    Cholesky factorisation ``A = L Lᵀ`` and two triangular solves (no inverse)."""
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(s)
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))) / L[j][j]
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))) / L[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i][i]
    return ca.vertcat(*x)
