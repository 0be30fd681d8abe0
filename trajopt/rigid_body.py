"""Rigid-body dynamics of a MuJoCo kinematic tree, written in CasADi SX.

The tree is read from a compiled ``mujoco.MjModel`` (hinge and slide joints only, so
``nq == nv``) and the algorithms follow MuJoCo's conventions exactly:

* forward kinematics as ``mj_kinematics`` (body offset, then each joint of the body in
  order, hinges rotating about their anchor, angles measured from ``qpos0``);
* ``M(q)`` by the composite-rigid-body algorithm, plus ``dof_armature`` on the diagonal
  (MuJoCo's ``mj_fullM``);
* ``bias(q, v) = C(q, v) v + g(q)`` by recursive Newton-Euler with zero joint
  acceleration and the gravity trick ``a_0 = -g`` (MuJoCo's ``qfrc_bias``).

Spatial vectors are expressed in the world frame about the world origin, motion vectors
as ``(ω, v_O)`` and force vectors as ``(n_O, f)`` (Featherstone's Plücker coordinates
with a fixed world frame), which needs no frame transforms between bodies.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import mujoco
import numpy as np


class UnsupportedModelError(ValueError):
    """The MJCF uses an element outside the supported subset; the message names it."""


def _quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion (w, x, y, z) → (3, 3) rotation matrix."""
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


def _skew(w) -> ca.SX:
    """[w]× for a 3-vector: skew(w) @ x == cross(w, x)."""
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]),
        ca.horzcat(w[2], 0, -w[0]),
        ca.horzcat(-w[1], w[0], 0),
    )


def _rotation(axis: np.ndarray, angle) -> ca.SX:
    """Rodrigues: rotation by ``angle`` rad about the unit ``axis`` (numeric, (3,))."""
    k = _skew(ca.DM(axis))
    return ca.SX.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


def _cross_motion(V, X):
    """V ×m X for spatial motion vectors (ω, v)."""
    w, v = V[:3], V[3:]
    return ca.vertcat(ca.cross(w, X[:3]), ca.cross(w, X[3:]) + ca.cross(v, X[:3]))


def _cross_force(V, F):
    """V ×f F for a motion vector V = (ω, v) and a force vector F = (n, f)."""
    w, v = V[:3], V[3:]
    return ca.vertcat(ca.cross(w, F[:3]) + ca.cross(v, F[3:]), ca.cross(w, F[3:]))


def _to_child(E, r, X):
    """Motion vector X = (ω, v) from a frame to a child frame posed (E, r) in it."""
    w, v = X[:3], X[3:]
    return ca.vertcat(E.T @ w, E.T @ (v + ca.cross(w, r)))


def _to_parent_force(E, r, F):
    """Force vector F = (n, f) from a child frame posed (E, r) to its parent frame."""
    n, f = E @ F[:3], E @ F[3:]
    return ca.vertcat(n + ca.cross(r, f), f)


def _inertia_times(mass: float, c, Ic, X):
    """Spatial inertia (mass, COM c, rotational inertia Ic about the COM) times X = (ω, v_O)."""
    w, v = X[:3], X[3:]
    p = mass * (v + ca.cross(w, c))  # linear momentum
    return ca.vertcat(Ic @ w + ca.cross(c, p), p)


@dataclass
class Kinematics:
    """Symbolic world poses of every body at configuration ``q``.

    Attributes:
        R: per body, (3, 3) world rotation of the body frame.
        p: per body, (3,) world position of the body frame origin, m.
        com: per body, (3,) world position of the body's centre of mass, m.
        inertia: per body, (3, 3) rotational inertia about the COM in world axes, kg m².
        S: per dof, (6,) motion subspace (ω, v_O) in world coordinates.
    """

    R: list
    p: list
    com: list
    inertia: list
    S: list


class RigidBodyTree:
    """Kinematic tree of hinge/slide joints taken from a compiled ``mujoco.MjModel``.

    Args:
        model: the compiled model. Raises ``UnsupportedModelError`` naming the first
            element outside the supported subset.
    """

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        self._check_supported(model)
        self.nv = model.nv
        self.nbody = model.nbody
        self.parent = model.body_parentid.copy()
        self.gravity = np.zeros(3) if model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY \
            else model.opt.gravity.copy()
        # Joints of each body, in MuJoCo's order; every joint has one dof with index = joint id.
        self.body_joints = [[] for _ in range(model.nbody)]
        for j in range(model.njnt):
            self.body_joints[model.jnt_bodyid[j]].append(j)
        self.body_rot = [_quat_to_mat(model.body_quat[b]) for b in range(model.nbody)]
        self.inertial_rot = [_quat_to_mat(model.body_iquat[b]) for b in range(model.nbody)]

    @staticmethod
    def _check_supported(m: mujoco.MjModel) -> None:
        def name(obj, i):
            return mujoco.mj_id2name(m, obj, i) or f"#{i}"

        for j in range(m.njnt):
            if int(m.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                kind = {0: 'free', 1: 'ball'}.get(int(m.jnt_type[j]), str(int(m.jnt_type[j])))
                raise UnsupportedModelError(
                    f"joint {name(mujoco.mjtObj.mjOBJ_JOINT, j)!r} is of type {kind}; "
                    "supported: hinge and slide joints (nq == nv)")
        if m.nq != m.nv:
            raise UnsupportedModelError(f"nq ({m.nq}) != nv ({m.nv}); only hinge/slide trees are supported")
        if m.ntendon:
            raise UnsupportedModelError(f"tendon {name(mujoco.mjtObj.mjOBJ_TENDON, 0)!r}: tendons are not supported")
        if m.neq:
            raise UnsupportedModelError(f"equality {name(mujoco.mjtObj.mjOBJ_EQUALITY, 0)!r}: equality constraints are not supported")
        for b in range(m.nbody):
            if m.body_gravcomp[b] != 0:
                raise UnsupportedModelError(f"body {name(mujoco.mjtObj.mjOBJ_BODY, b)!r}: gravcomp is not supported")
        if m.opt.density != 0 or m.opt.viscosity != 0:
            raise UnsupportedModelError("option density/viscosity (fluid forces) are not supported")

    # ------------------------------------------------------------------ kinematics
    def kinematics(self, q) -> Kinematics:
        """World poses and motion subspaces at ``q`` ((nv,) SX), as ``mj_kinematics``."""
        m = self.model
        R = [ca.SX.eye(3)] + [None] * (self.nbody - 1)
        p = [ca.SX.zeros(3)] + [None] * (self.nbody - 1)
        com = [ca.SX.zeros(3)] * self.nbody
        inertia = [ca.SX.zeros(3, 3)] * self.nbody
        S = [None] * self.nv
        for b in range(1, self.nbody):
            par = self.parent[b]
            Rb = R[par] @ ca.DM(self.body_rot[b])
            pb = p[par] + R[par] @ ca.DM(m.body_pos[b])
            for j in self.body_joints[b]:
                axis_local = m.jnt_axis[j]
                anchor = pb + Rb @ ca.DM(m.jnt_pos[j])
                axis = Rb @ ca.DM(axis_local)
                dq = q[m.jnt_dofadr[j]] - m.qpos0[m.jnt_qposadr[j]]
                if int(m.jnt_type[j]) == mujoco.mjtJoint.mjJNT_HINGE:
                    S[m.jnt_dofadr[j]] = ca.vertcat(axis, ca.cross(anchor, axis))
                    Rb = Rb @ _rotation(axis_local, dq)
                    pb = anchor - Rb @ ca.DM(m.jnt_pos[j])
                else:
                    S[m.jnt_dofadr[j]] = ca.vertcat(ca.SX.zeros(3), axis)
                    pb = pb + axis * dq
            R[b], p[b] = Rb, pb
            com[b] = pb + Rb @ ca.DM(m.body_ipos[b])
            Ri = Rb @ ca.DM(self.inertial_rot[b])
            inertia[b] = Ri @ ca.diag(ca.DM(m.body_inertia[b])) @ Ri.T
        return Kinematics(R=R, p=p, com=com, inertia=inertia, S=S)

    def _spatial_inertia(self, kin: Kinematics, b: int) -> ca.SX:
        """(6, 6) spatial inertia of body b about the world origin, (ω, v_O) coordinates."""
        mass = float(self.model.body_mass[b])
        C = _skew(kin.com[b])
        top = ca.horzcat(kin.inertia[b] + mass * (C @ C.T), mass * C)
        bottom = ca.horzcat(mass * C.T, mass * ca.SX.eye(3))
        return ca.vertcat(top, bottom)

    # ------------------------------------------------------------------ dynamics
    def mass_matrix(self, q, kin: Kinematics | None = None) -> ca.SX:
        """(nv, nv) joint-space inertia M(q) incl. armature (CRBA), kg / kg m²."""
        m = self.model
        kin = kin or self.kinematics(q)
        composite = [None] * self.nbody
        for b in range(self.nbody - 1, 0, -1):
            Ib = self._spatial_inertia(kin, b)
            composite[b] = Ib if composite[b] is None else composite[b] + Ib
            par = self.parent[b]
            if par > 0:
                composite[par] = composite[b] if composite[par] is None else composite[par] + composite[b]
        M = ca.SX.zeros(self.nv, self.nv)
        for i in range(self.nv):
            b = m.dof_bodyid[i]
            F = composite[b] @ kin.S[i]
            j = i
            while j >= 0:  # i and all its ancestor dofs (dof_parentid chain)
                M[i, j] = ca.dot(kin.S[j], F)
                M[j, i] = M[i, j]
                j = m.dof_parentid[j]
            M[i, i] += m.dof_armature[i]
        return M

    def bias(self, q, v, kin: Kinematics | None = None) -> ca.SX:
        """(nv,) C(q, v) v + g(q) by recursive Newton-Euler (MuJoCo's ``qfrc_bias``)."""
        return self.inverse_dynamics(q, v, None, kin)

    def inverse_dynamics(self, q, v, a=None, kin: Kinematics | None = None) -> ca.SX:
        """(nv,) M(q) a + C(q, v) v + g(q) by recursive Newton-Euler, armature included.

        With ``a = None`` this is the bias force. The NLP's dynamics residual uses this form:
        one O(n) recursion instead of forming the dense M(q) and multiplying, which keeps
        the residual's expression graph — and its Hessian — several times smaller.
        """
        m = self.model
        kin = kin or self.kinematics(q)
        V = [ca.SX.zeros(6)] * self.nbody
        A = [ca.vertcat(ca.SX.zeros(3), ca.DM(-self.gravity))] + [None] * (self.nbody - 1)
        force = [None] * self.nbody
        for b in range(1, self.nbody):
            Vb, Ab = V[self.parent[b]], A[self.parent[b]]
            for j in self.body_joints[b]:
                d = m.jnt_dofadr[j]
                Vb = Vb + kin.S[d] * v[d]
                Ab = Ab + _cross_motion(Vb, kin.S[d]) * v[d]  # Ṡ_d v_d, Ṡ_d = V ×m S_d
                if a is not None:
                    Ab = Ab + kin.S[d] * a[d]
            V[b], A[b] = Vb, Ab
            Ib = self._spatial_inertia(kin, b)
            force[b] = Ib @ Ab + _cross_force(Vb, Ib @ Vb)
        for b in range(self.nbody - 1, 0, -1):
            par = self.parent[b]
            if par > 0:
                force[par] = force[par] + force[b]
        tau = [ca.dot(kin.S[d], force[m.dof_bodyid[d]]) for d in range(self.nv)]
        if a is not None:
            tau = [tau[d] + m.dof_armature[d] * a[d] for d in range(self.nv)]
        return ca.vertcat(*tau)

    def inverse_dynamics_local(self, q, v, a) -> ca.SX:
        """(nv,) M(q) a + C(q, v) v + g(q) by Featherstone's RNEA in body-local frames.

        Each joint gets its own frame F_j (after the joint), in which its motion subspace is
        the constant S_j = (k, a × k) for a hinge of axis k through anchor a (MuJoCo's
        ``jnt_axis``, ``jnt_pos``) and (0, k) for a slide; the only q-dependence is the
        joint transform itself (rotation E = R(k, θ), translation a − E a; or k θ), and the
        body inertias are numeric constants. The same quantity as ``inverse_dynamics``, but
        an expression graph whose Hessian is several times smaller (the NLP's hot path).
        """
        m = self.model
        g = ca.DM(-self.gravity)
        V = [ca.SX.zeros(6)] + [None] * (self.nbody - 1)
        A = [ca.vertcat(ca.SX.zeros(3), g)] + [None] * (self.nbody - 1)
        chain = [None] * self.nbody  # per body: [(E, r, S, dof)] of its tree offset and joints
        force = [None] * self.nbody
        for b in range(1, self.nbody):
            par = self.parent[b]
            E0, r0 = ca.DM(self.body_rot[b]), ca.DM(m.body_pos[b])
            Vb, Ab = _to_child(E0, r0, V[par]), _to_child(E0, r0, A[par])
            links = [(E0, r0, None, None)]
            for j in self.body_joints[b]:
                d = m.jnt_dofadr[j]
                k = ca.DM(m.jnt_axis[j])
                dq = q[d] - m.qpos0[m.jnt_qposadr[j]]
                if int(m.jnt_type[j]) == mujoco.mjtJoint.mjJNT_HINGE:
                    anchor = ca.DM(m.jnt_pos[j])
                    E = _rotation(m.jnt_axis[j], dq)
                    r = anchor - E @ anchor
                    S = ca.vertcat(k, ca.cross(anchor, k))
                else:
                    E, r = ca.DM.eye(3), k * dq
                    S = ca.vertcat(ca.DM.zeros(3), k)
                Vb = _to_child(E, r, Vb) + S * v[d]
                Ab = _to_child(E, r, Ab) + S * a[d] + _cross_motion(Vb, S) * v[d]
                links.append((E, r, S, d))
            V[b], A[b], chain[b] = Vb, Ab, links
            mass = float(m.body_mass[b])
            c = ca.DM(m.body_ipos[b])
            Ri = self.inertial_rot[b]
            Ic = ca.DM(Ri @ np.diag(m.body_inertia[b]) @ Ri.T)
            force[b] = _inertia_times(mass, c, Ic, Ab) + _cross_force(Vb, _inertia_times(mass, c, Ic, Vb))
        tau = [None] * self.nv
        for b in range(self.nbody - 1, 0, -1):
            F = force[b]
            for E, r, S, d in reversed(chain[b]):
                if S is not None:
                    tau[d] = ca.dot(S, F) + m.dof_armature[d] * a[d]
                F = _to_parent_force(E, r, F)
            par = self.parent[b]
            if par > 0:
                force[par] = force[par] + F
        return ca.vertcat(*tau)

    def potential_energy(self, q, kin: Kinematics | None = None) -> ca.SX:
        """Gravitational potential energy −Σ m_b g·c_b, J (springs not included)."""
        kin = kin or self.kinematics(q)
        g = ca.DM(self.gravity)
        return -sum(float(self.model.body_mass[b]) * ca.dot(g, kin.com[b]) for b in range(1, self.nbody))

    def center_of_mass(self, q, kin: Kinematics | None = None) -> ca.SX:
        """(3,) world position of the whole robot's centre of mass, m."""
        kin = kin or self.kinematics(q)
        masses = self.model.body_mass
        total = float(np.sum(masses[1:]))
        return sum(float(masses[b]) * kin.com[b] for b in range(1, self.nbody)) / total
