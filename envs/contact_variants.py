"""Simulator contact variants: how the environments' MuJoCo model touches the ground.

One class per variant, chosen by name from :data:`SIM_CONTACTS` (see docs/ARCHITECTURE.md, "simulator
contact variants"). A variant is applied to a freshly loaded ``mujoco.MjModel`` by
:meth:`ContactVariant.configure`; variants whose forces MuJoCo does not compute itself
(``external = True``) also set ``data.xfrc_applied`` / ``data.qfrc_applied`` in
:meth:`ContactVariant.apply`, which the environment calls before *every* physics step, between
``mj_step1`` and ``mj_step2`` (so the force uses the positions and velocities of that very step).

=====================  ========================================================================
name                   what it changes
=====================  ========================================================================
``mujoco``             nothing: the MJCF as it is (soft constraint contact, pyramidal cone)
``mujoco_stiff``       floor and foot geoms ``solref = (0.005, 1)`` (time constant 5 ms)
``mujoco_soft``        floor and foot geoms ``solref = (0.05, 1)`` (time constant 50 ms)
``mujoco_elliptic``    ``opt.cone = elliptic`` (elliptic instead of pyramidal friction cone)
``smooth``             the report's smooth soft contact as an external force at the foot sites,
                       MuJoCo's floor contact off; the leg's mechanical stop as the report's
                       smooth (tanh-blended) stop instead of MuJoCo's joint limit
``spring_damper``      the report's non-smooth linear spring-damper ground with an if-then,
                       external force at the foot sites, MuJoCo's floor contact off
=====================  ========================================================================

Gap function (both external models): ``Φ = z_site − r_foot``, the height of the bottom of the
foot sphere above the floor plane z = 0, m; ``ż, ẋ, ẏ`` are the world-frame linear velocity of
the foot site (the sphere centre), m/s. The force acts at the foot site, world frame, N.
MuJoCo's ground contact of the feet is off: the foot geoms' ``contype``/``conaffinity`` are set
to 0, so the feet meet the floor only through the external force. The torso's collision box
keeps MuJoCo's floor contact (a robot that falls lands on its torso instead of sinking through
the floor; the environments terminate on a fall anyway).

The robot's numbers come from its MJCF, read by ``assets.mjcf_spec`` as the planner reads them:
``f0, κ, υ̂`` from ``<custom><numeric name="soft_contact">``, ``μ`` of the foot–floor pair; for
the smooth stop the joints named in ``<custom><text name="stop_joints">`` (``leg`` in the hoppers,
none in the biped), ``k_stop, b_stop`` from ``<custom><numeric name="stop_spring">`` (N/m, N·s/m)
and ``κ_s`` from ``<custom><numeric name="stop_blend">`` (1/m). One number belongs to a variant,
not to a robot: the ``spring_damper`` ground's damping ``b`` (:attr:`SpringDamperContact.damping`),
which the report leaves open.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

from assets.mjcf_spec import DISSIPATION_SMOOTHING, custom_numeric, foot_sites, stop_joint_ids
from assets.terrain import Terrain, planar_tangent

#: The floor geom of every scene (``assets/mjcf/<robot>/scene.xml``).
FLOOR_GEOM = "floor"
#: the y axis, the planar tangent frame's second direction (external forces on terrain)
_EY = np.array([0.0, 1.0, 0.0])


def foot_site_ids(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the contact sites (``assets.mjcf_spec.foot_sites``), in site order."""
    ids = [f.site_id for f in foot_sites(model)]
    if not ids:
        raise ValueError("model has no contact site named 'foot' or '*_foot'")
    return np.array(ids, dtype=int)


def foot_geom_ids(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the foot spheres: the geom with the same name as each contact site."""
    return np.array([f.geom_id for f in foot_sites(model)], dtype=int)


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray:
    values = custom_numeric(model, name)
    if values is None:
        raise ValueError(f"model lacks <custom><numeric name={name!r}>, needed by this contact variant")
    return values


# --------------------------------------------------------------------------- force laws
def softplus_normal_force(phi, f0: float, kappa: float):
    """Report, "Implementation of contact models / Soft contacts":

        λ_n(Φ) = f0 · log2(1 + 2^(−κ Φ / f0))

    Φ gap in m, f0 in N, κ in N/m; returns N (≥ 0). Evaluated in the overflow-free form
    ``max(a, 0) + log2(1 + 2^−|a|)`` with ``a = −κΦ/f0``. For Φ ≪ 0 it tends to the linear
    spring ``−κ Φ``; at Φ = 0 it is ``f0``; for Φ ≫ 0 it decays like ``2^(−κΦ/f0)``.
    """
    a = -kappa * np.asarray(phi, dtype=float) / f0
    return f0 * (np.maximum(a, 0.0) + np.log2(1.0 + np.exp2(-np.abs(a))))


def _softplus_normal_force_scalar(phi: float, f0: float, kappa: float) -> float:
    """:func:`softplus_normal_force` for one Python float (the simulator's per-step path: math
    instead of numpy, about 10× less call overhead; equal to it to rounding, tested)."""
    a = -kappa * phi / f0
    return f0 * (max(a, 0.0) + math.log2(1.0 + math.exp2(-abs(a))))


def dissipation_factor(zdot: float, c: float) -> float:
    """Hunt–Crossley factor ``h(1 − c ż) / h(1)``, ``h(y) = (y + √(y² + δ²))/2`` (a smooth
    max(y, 0)) that multiplies the softplus normal force when the MJCF has a
    ``soft_contact_damping`` numeric ``c`` (s/m); ż is the foot's normal velocity, m/s.
    The planner's soft model (``trajopt.contact.soft``) applies the same law."""
    def h(y):
        return 0.5 * (y + math.sqrt(y * y + DISSIPATION_SMOOTHING**2))

    return h(1.0 - c * zdot) / h(1.0)


def tanh_friction_force(lambda_n, upsilon, mu: float, upsilon_hat: float):
    """Report, same section: ``λ_t = −μ λ_n tanh(υ / υ̂)``, the smooth stand-in for Coulomb
    friction. υ tangential velocity (m/s), per axis (x and y independently: the report's
    "friction square"); returns N."""
    return -mu * lambda_n * np.tanh(np.asarray(upsilon, dtype=float) / upsilon_hat)


def spring_damper_force(phi: float, vel, k: float, b: float) -> tuple:
    """Report, "Soft contacts", the non-smooth example:

        F_z = −k z − b ż   if z < 0, else 0
        F_x = −b ẋ         if z < 0, else 0        (and F_y = −b ẏ in 3D)

    with z = Φ the gap (m) and ``vel`` the (3,) site velocity (m/s); returns the force
    (fx, fy, fz), N.
    The normal force is *not* clipped at zero: it is the report's linear law as written
    (it may pull briefly while the foot leaves the ground fast).
    """
    if phi >= 0.0:
        return (0.0, 0.0, 0.0)
    return (-b * vel[0], -b * vel[1], -k * phi - b * vel[2])


def smooth_stop_force(r: float, rdot: float, r_min: float, r_max: float,
                      k_stop: float, b_stop: float, kappa_s: float) -> float:
    """Report, "Joint limits": the switching spring-damper of the mechanical stop, blended with
    tanh. With the MJCF's series spring already in MuJoCo's actuator (``f1 = k_l (u − r)``), the
    part that is *added* is ``σ (f2 − f1)`` = the stop's own spring-damper, weighted:

        upper end:  Δ = r − r_max,  σ = (1 + tanh(κ_s Δ)) / 2,   F = σ (−k_stop Δ − b_stop ṙ)
        lower end:  Δ = r − r_min,  σ = (1 − tanh(κ_s Δ)) / 2,   F = σ (−k_stop Δ − b_stop ṙ)

    r in m, ṙ in m/s, k_stop N/m, b_stop N·s/m, κ_s 1/m; returns the generalised force on the
    joint, N (the sum of both ends).
    """
    d_hi = r - r_max
    d_lo = r - r_min
    s_hi = 0.5 * (1.0 + math.tanh(kappa_s * d_hi))
    s_lo = 0.5 * (1.0 - math.tanh(kappa_s * d_lo))
    return float(s_hi * (-k_stop * d_hi - b_stop * rdot) + s_lo * (-k_stop * d_lo - b_stop * rdot))


# --------------------------------------------------------------------------- variants
class ContactVariant:
    """Base class. ``configure(model)`` once after loading; ``apply(model, data)`` before every
    physics step when ``external`` is True.

    After ``apply``, :attr:`last_force` holds the (n_feet, 3) world-frame ground force at each
    foot site in N (zeros for the MuJoCo variants, whose forces live in ``data.contact``)."""

    name = "base"
    external = False
    #: physics steps per MJCF timestep (an external variant divides ``opt.timestep`` by it)
    substeps = 1

    def configure(self, model: mujoco.MjModel) -> None:
        self.site_ids = foot_site_ids(model)
        self.last_force = np.zeros((len(self.site_ids), 3))

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:  # pragma: no cover
        pass


class MujocoContact(ContactVariant):
    """``mujoco``: the MJCF's own contact settings, unchanged."""

    name = "mujoco"


class _MujocoSolref(ContactVariant):
    timeconst = 0.02

    def configure(self, model):
        super().configure(model)
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        for g in [floor, *foot_geom_ids(model)]:
            model.geom_solref[g] = (self.timeconst, 1.0)


class MujocoStiff(_MujocoSolref):
    """``mujoco_stiff``: floor and foot geoms ``solref = (0.005 s, damping ratio 1)``.
    (MuJoCo needs timeconst ≥ 2·timestep; 0.005 ≥ 2·0.002 holds.)"""

    name = "mujoco_stiff"
    timeconst = 0.005


class MujocoSoft(_MujocoSolref):
    """``mujoco_soft``: floor and foot geoms ``solref = (0.05 s, damping ratio 1)``."""

    name = "mujoco_soft"
    timeconst = 0.05


class MujocoElliptic(ContactVariant):
    """``mujoco_elliptic``: elliptic friction cone (``opt.cone = mjCONE_ELLIPTIC``)."""

    name = "mujoco_elliptic"

    def configure(self, model):
        super().configure(model)
        model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC


def effective_masses(model: mujoco.MjModel, site_ids, dof_ids=()) -> tuple[np.ndarray, np.ndarray]:
    """Operational-space masses at the ``home`` keyframe (``qpos0`` if there is none), kg:
    per foot site ``(m_tangential, m_normal)`` = 1 / (J M⁻¹ Jᵀ) on the x/y (smallest) and z
    diagonals, and per dof ``1 / (M⁻¹)_rr``. The inertia the explicit forces push against."""
    d = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, d, key)
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, M)  # MuJoCo 4: (m, d, dst)
    Minv = np.linalg.inv(M)
    feet = []
    for s in site_ids:
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, d, jac, None, s)
        lam_inv = np.diag(jac @ Minv @ jac.T)
        tangential = max(lam_inv[0], lam_inv[1])
        feet.append((1.0 / tangential, 1.0 / lam_inv[2]))
    return np.array(feet), np.array([1.0 / Minv[i, i] for i in dof_ids])


class _ExternalGround(ContactVariant):
    """Shared part of the two external-force ground models: MuJoCo contact of the foot geoms
    off, per-foot gap and velocity, force written to ``xfrc_applied`` of the foot's body as a
    force at the site plus the torque ``(p_site − p_com) × F`` about the body's centre of mass.

    Time step. These forces are evaluated once per physics step from the state at its start,
    i.e. explicitly, while MuJoCo integrates its own joint damping implicitly. A law of
    damping slope ``c`` (N·s/m) on an effective mass ``m`` makes the velocity overshoot zero in
    one step (chatter) when ``c·h/m > 1`` and diverge past 2; a stiffness ``k`` needs
    ``√(k/m)·h`` well below 2. :meth:`choose_substeps` therefore divides the MJCF timestep by
    the smallest integer ``n`` (:attr:`substeps`, ≤ 16) with ``c·h/m ≤ 0.8`` and
    ``√(k/m)·h ≤ 0.5`` for every law of the variant, with the masses of
    :func:`effective_masses` at the home keyframe and the stance load (weight / number of
    feet) for the tanh friction slope. The environment keeps its control period
    (``frame_skip`` × ``substeps`` physics steps).
    """

    external = True
    DAMPING_LIMIT = 0.8
    STIFFNESS_LIMIT = 0.5
    MAX_SUBSTEPS = 16

    def configure(self, model):
        super().configure(model)
        geoms = foot_geom_ids(model)
        model.geom_contype[geoms] = 0
        model.geom_conaffinity[geoms] = 0
        self.radius = model.geom_size[geoms, 0].tolist()
        self.mu = [float(f.mu) for f in foot_sites(model)]
        self.body_ids = model.site_bodyid[self.site_ids].copy()
        if len(set(self.body_ids.tolist())) != len(self.body_ids):
            raise ValueError("two foot sites on one body are not supported")
        self._vel = np.zeros(6)
        #: the scene's ground (assets.terrain): the flat floor keeps the z-is-the-gap path below
        self.terrain = Terrain.from_model(model)
        self.stance_load = float(model.body_subtreemass[0] * -model.opt.gravity[2]) / len(self.site_ids)

    def explicit_laws(self, model) -> list[tuple[str, float, float, float]]:
        """``(name, damping slope N·s/m, stiffness N/m, effective mass kg)`` of each law."""
        raise NotImplementedError

    def choose_substeps(self, model) -> int:
        """Smallest substep count meeting the limits above (see the class docstring)."""
        h = model.opt.timestep
        n = 1
        for _, c, k, m in self.explicit_laws(model):
            n = max(n, math.ceil(c * h / (m * self.DAMPING_LIMIT) - 1e-12),
                    math.ceil(math.sqrt(k / m) * h / self.STIFFNESS_LIMIT - 1e-12))
        return min(n, self.MAX_SUBSTEPS)

    def _set_substeps(self, model) -> None:
        self.substeps = self.choose_substeps(model)
        model.opt.timestep = model.opt.timestep / self.substeps

    def _force(self, i: int, phi: float, vel: list) -> tuple:
        """World force (fx, fy, fz) in N on foot ``i`` at gap ``phi`` (m) and site velocity
        ``vel`` = [vx, vy, vz] (m/s)."""
        raise NotImplementedError

    def apply(self, model, data):
        # once per physics step: scalar Python floats throughout (numpy's per-call overhead on
        # 3-vectors was most of the external variants' step time)
        flat = self.terrain.flat
        for i, (s, b) in enumerate(zip(self.site_ids, self.body_ids)):
            px, py, pz = data.site_xpos[s].tolist()
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, s, self._vel, 0)
            if flat:
                f = fx, fy, fz = self._force(i, pz - self.radius[i], self._vel[3:].tolist())
            else:
                f = fx, fy, fz = self._terrain_force(i, (px, py, pz), self._vel[3:])
            self.last_force[i] = f
            cx, cy, cz = data.xipos[b].tolist()
            ax, ay, az = px - cx, py - cy, pz - cz
            # the force at the site plus its torque (p_site − p_com) × F about the body's CoM
            data.xfrc_applied[b] = (fx, fy, fz, ay * fz - az * fy, az * fx - ax * fz, ax * fy - ay * fx)


    def _terrain_force(self, i, p, vel):
        """The law of :meth:`_force` in the ground's contact frame at the foot (normal n from
        the terrain distance's gradient, planar tangent t = (n_z, 0, −n_x)), back in world
        components — the planner's frame (trajopt.contact.base)."""
        n = self.terrain.normal(p)
        t = np.array(planar_tangent(n), dtype=float)
        local = self._force(i, self.terrain.distance(p) - self.radius[i],
                            [float(t @ vel), float(vel[1]), float(n @ vel)])
        f = local[0] * t + local[1] * _EY + local[2] * n
        return float(f[0]), float(f[1]), float(f[2])


class SmoothContact(_ExternalGround):
    """``smooth``: the report's smooth ground model (see :func:`softplus_normal_force`,
    :func:`tanh_friction_force`) with ``f0, κ, υ̂`` from the MJCF ``soft_contact`` numeric and
    ``μ`` from the foot geom, plus, for each joint of :func:`stop_joint_ids` (the hoppers'
    ``leg``), MuJoCo's joint limit switched off and replaced by :func:`smooth_stop_force`
    (written to ``qfrc_applied`` of that dof).

    Time step: the tanh friction is a viscous damper of slope ``μ λ_n / υ̂`` near zero slip; an
    explicit step of it is stable only while slope · h / m_foot < 2, which at the MJCF's 2 ms
    need not hold for a light foot and a small υ̂ (the foot's velocity then flips sign every
    step). The substep rule of :class:`_ExternalGround` divides the step until it holds.

    The report's normal law is purely elastic; with a ``soft_contact_damping`` numeric ``c`` in
    the MJCF it is multiplied by the planner's Hunt–Crossley factor
    (:func:`dissipation_factor`), so the matched case stays matched.
    """

    name = "smooth"

    def configure(self, model):
        super().configure(model)
        self.f0, self.kappa, self.upsilon_hat = (float(v) for v in _numeric(model, "soft_contact")[:3])
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "soft_contact_damping")
        self.dissipation = float(_numeric(model, "soft_contact_damping")[0]) if i >= 0 else 0.0
        self.stops = []
        joints = stop_joint_ids(model)
        if joints:
            k_stop, b_stop = _numeric(model, "stop_spring")[:2]
            kappa_s = float(_numeric(model, "stop_blend")[0])
            for j in joints:
                if int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)):
                    raise ValueError("stop joints must be slide or hinge joints")
                r_min, r_max = model.jnt_range[j]
                self.stops.append((int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]),
                                   float(r_min), float(r_max), float(k_stop), float(b_stop), kappa_s))
                model.jnt_limited[j] = 0
        self.last_stop_force = np.zeros(len(self.stops))
        self._set_substeps(model)

    def explicit_laws(self, model):
        feet, dofs = effective_masses(model, self.site_ids, [s[1] for s in self.stops])
        laws = []
        for i, (m_t, m_n) in enumerate(feet):
            laws.append(("tanh friction", self.mu[i] * self.stance_load / self.upsilon_hat, 0.0, m_t))
            laws.append(("softplus normal", 0.0, self.kappa, m_n))  # max slope of λ_n is κ
            if self.dissipation:  # ∂λ_n/∂ż = −c λ_spring: a damper of c × the stance load
                laws.append(("Hunt-Crossley damping", self.dissipation * self.stance_load, 0.0, m_n))
        for (_, _, _, _, k, b, _), m_r in zip(self.stops, dofs):
            laws.append(("smooth stop", b, k, m_r))
        return laws

    def _force(self, i, phi, vel):
        # softplus_normal_force, dissipation_factor and tanh_friction_force for one foot, in
        # Python floats (vel: [vx, vy, vz] m/s); equal to the array functions, tested
        ln = _softplus_normal_force_scalar(phi, self.f0, self.kappa)
        if self.dissipation:
            ln *= dissipation_factor(vel[2], self.dissipation)
        k, uh = -self.mu[i] * ln, self.upsilon_hat
        return (k * math.tanh(vel[0] / uh), k * math.tanh(vel[1] / uh), ln)

    def apply(self, model, data):
        super().apply(model, data)
        for n, (qadr, dadr, r_min, r_max, k, b, ks) in enumerate(self.stops):
            f = smooth_stop_force(float(data.qpos[qadr]), float(data.qvel[dadr]), r_min, r_max, k, b, ks)
            data.qfrc_applied[dadr] = f
            self.last_stop_force[n] = f


class SpringDamperContact(_ExternalGround):
    """``spring_damper``: the report's non-smooth ground (:func:`spring_damper_force`).

    ``k`` = the MJCF's smooth-contact κ (the linear spring that the softplus approximates, so
    both external models have the same stiffness), ``b`` = :attr:`damping` = 100 N·s/m in
    both directions (the explicit update needs ``b·h/m_foot`` < 1: 0.59 for a 0.34 kg foot at
    2 ms; the substep rule checks it). The stop stays MuJoCo's joint limit."""

    name = "spring_damper"
    damping = 100.0

    def configure(self, model):
        super().configure(model)
        self.k = float(_numeric(model, "soft_contact")[1])
        self.b = self.damping
        self._set_substeps(model)

    def explicit_laws(self, model):
        feet, _ = effective_masses(model, self.site_ids)
        laws = []
        for m_t, m_n in feet:
            laws.append(("tangential damper", self.b, 0.0, m_t))
            laws.append(("normal spring-damper", self.b, self.k, m_n))
        return laws

    def _force(self, i, phi, vel):
        return spring_damper_force(phi, vel, self.k, self.b)


#: Registry of the simulator contact variants, by the names of docs/ARCHITECTURE.md.
SIM_CONTACTS: dict[str, type[ContactVariant]] = {
    cls.name: cls for cls in (MujocoContact, MujocoStiff, MujocoSoft, MujocoElliptic,
                              SmoothContact, SpringDamperContact)
}


def make_contact(name: str, model: mujoco.MjModel) -> ContactVariant:
    """Configure ``model`` (in place) for the variant ``name`` and return the variant object."""
    if name not in SIM_CONTACTS:
        raise ValueError(f"unknown sim_contact {name!r}; allowed: {', '.join(SIM_CONTACTS)}")
    variant = SIM_CONTACTS[name]()
    variant.configure(model)
    return variant
