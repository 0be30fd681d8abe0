"""What a planning contact model provides to the transcription (report, "Modelling of
contact forces" and "Implementation of contact models").

Per transcription point a model sees the configuration ``q`` (nq,), velocity ``v`` (nv,)
and its own decision variables ``z`` (n_vars,), and returns

* ``forces``: the ground reaction of every contact site, world frame, (3 nc,) in N;
* ``inequalities``: expressions that must be ≥ 0 (no penetration, friction cone, ...);
* ``products``: complementarity products that must be ≤ 0 given the inequalities (ideally
  = 0). The transcription relaxes them to ``≤ ε`` (homotopy) or ``≤ s`` with a penalised
  slack ``s ≥ 0`` (elastic mode).

Hard models carry forces as decision variables scaled by the robot's weight W = m g, so
that z is O(1); complementarity products are therefore in m (distance × force/W) or m/s.
"""
from __future__ import annotations

import casadi as ca
import numpy as np


class ContactModel:
    name: str = ""
    hard: bool = False

    def __init__(self, robot):
        self.robot = robot
        self.nc = robot.nc
        self.axes = robot.tangent_axes
        self.W = robot.weight
        self.terrain = getattr(robot, "terrain", None)
        if self.terrain is not None and not self.terrain.flat and self.axes != (0,):
            raise ValueError("terrain boxes are supported for robots that move in the x-z plane only")

    # ---------------------------------------------------------------- variables
    @property
    def n_vars(self) -> int:
        return 0

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(self.n_vars), np.zeros(self.n_vars)

    def guess(self, q: np.ndarray) -> np.ndarray:
        return np.zeros(self.n_vars)

    def variables_from_forces(self, F: np.ndarray) -> np.ndarray:
        """(n_vars,) variables that produce the world-frame contact forces F (nc, 3), N
        (a warm start from another plan). Models without variables return an empty array."""
        return np.zeros(self.n_vars)

    # ---------------------------------------------------------------- geometry
    def gap_and_velocity(self, q, v):
        """Per contact: Φ (signed distance foot sphere – ground, m) and the site velocity (3,) in
        the contact frame's components: index 2 the normal, the tangential axes at their world
        indices. On the flat floor that frame is the world's; on terrain (assets.terrain) the
        normal is the distance's gradient and the (planar) tangent ``(n_z, 0, −n_x)``, and the
        models' forces, written in the same components, go back through :meth:`to_world`."""
        p = self.robot.site_pos(q)
        pdot = self.robot.site_vel(q, v)
        if self.terrain is None or self.terrain.flat:
            gaps = [p[3 * c + 2] - self.robot.contacts[c].radius for c in range(self.nc)]
            vels = [pdot[3 * c: 3 * c + 3] for c in range(self.nc)]
            return gaps, vels
        gaps, vels = [], []
        for c in range(self.nc):
            pc, vc = p[3 * c: 3 * c + 3], pdot[3 * c: 3 * c + 3]
            d, n, t = self._ground()(pc)
            gaps.append(d - self.robot.contacts[c].radius)
            vels.append(ca.vertcat(ca.dot(t, vc), ca.dot(ca.DM([0, 1, 0]), vc), ca.dot(n, vc)))
        return gaps, vels

    def gaps(self, q):
        """(nc,) gap expressions Φ(q) alone (the non-penetration samples between the nodes on
        terrain, ``trajopt.transcription.TERRAIN_SAMPLES``)."""
        p = self.robot.site_pos(q)
        if self.terrain is None or self.terrain.flat:
            return ca.vertcat(*[p[3 * c + 2] - self.robot.contacts[c].radius for c in range(self.nc)])
        return ca.vertcat(*[self._ground()(p[3 * c: 3 * c + 3])[0] - self.robot.contacts[c].radius
                            for c in range(self.nc)])

    def _ground(self):
        """CasADi Function p (3,) -> (distance, unit normal (3,), tangent (3,)) of the terrain,
        built once (the normal is the gradient of the smooth distance, normalised)."""
        fn = getattr(self, "_ground_fn", None)
        if fn is None:
            from assets.terrain import planar_tangent

            p = ca.SX.sym("p", 3)
            d = self.terrain.distance(p, ca)
            g = ca.gradient(d, p)
            n = g / ca.sqrt(ca.dot(g, g) + 1e-18)
            fn = self._ground_fn = ca.Function("ground", [p], [d, n, ca.vertcat(*planar_tangent(n))])
        return fn

    def _frame(self, pc):
        """(normal, tangent) 3-vectors of the ground at the point pc (terrain only)."""
        _, n, t = self._ground()(pc)
        return n, t

    def to_world(self, q, local):
        """World-frame forces (3 nc,) from forces in the contact frames' components (see
        :meth:`gap_and_velocity`): identity on the flat floor."""
        if self.terrain is None or self.terrain.flat:
            return local
        p = self.robot.site_pos(q)
        out = []
        for c in range(self.nc):
            n, t = self._frame(p[3 * c: 3 * c + 3])
            f = local[3 * c: 3 * c + 3]
            out.append(f[0] * t + f[1] * ca.DM([0, 1, 0]) + f[2] * n)
        return ca.vertcat(*out)

    # ---------------------------------------------------------------- physics
    def forces(self, q, v, z):
        raise NotImplementedError

    def inequalities(self, q, v, z):
        return ca.SX.zeros(0)

    def products(self, q, v, z):
        return ca.SX.zeros(0)

    def gap_row(self, c: int) -> int:
        """Index of contact c's gap Φ among the rows of :meth:`inequalities`."""
        raise NotImplementedError

    def fixed_schedule(self, ineq: np.ndarray, z: np.ndarray, friction: bool = True) -> tuple[list, list, list]:
        """The branch of every complementarity pair that one point of a plan is in, as bounds.

        Args:
            ineq: the point's :meth:`inequalities` (values), z: its variables (values).
            friction: also fix sticking or sliding (Coulomb); False fixes stance or flight only
                and keeps the friction's complementarity in stance.
        Returns:
            (rows of ``inequalities`` that become equalities = 0, indices of z fixed to 0, rows
            of :meth:`products` that stay constraints). Every other product is then zero by the
            bounds alone. A pair's branch is the factor that is smaller in the plan (both are
            ≥ 0 and their product ≤ ε); the no-slip and Coulomb models say which factors follow.
        """
        return [], [], []


class HardContact(ContactModel):
    """Shared part of the complementarity models: per contact, ``per_contact`` scaled force
    variables starting with λ_n / W; subclasses say how the tangential force is made of them."""

    hard = True
    per_contact: int = 1

    @property
    def n_vars(self) -> int:
        return self.nc * self.per_contact

    def normal_and_tangential(self, z, c):
        """(λ_n / W, [λ_t / W per tangential axis]) of contact c."""
        raise NotImplementedError

    def set_tangential(self, z, base: int, i: int, ft: float) -> None:
        """Write the variables of tangential axis i of the contact starting at z[base] that
        give the scaled friction force ft (numeric; used for warm starts)."""
        raise NotImplementedError

    def variables_from_forces(self, F):
        z = np.zeros(self.n_vars)
        for c in range(self.nc):
            base = c * self.per_contact
            z[base] = max(F[c, 2], 0.0) / self.W
            for i, axis in enumerate(self.axes):
                self.set_tangential(z, base, i, F[c, axis] / self.W)
        return z

    def in_flight(self, ineq, z, c) -> bool:
        """Contact c's normal pair branch: λ_n = 0 (True) or Φ = 0 (False), the smaller."""
        return z[c * self.per_contact] < ineq[self.gap_row(c)]

    def forces(self, q, v, z):
        out = []
        for c in range(self.nc):
            ln, lts = self.normal_and_tangential(z, c)
            f = [0, 0, self.W * ln]
            for axis, lt in zip(self.axes, lts):
                f[axis] = self.W * lt
            out.append(ca.vertcat(*f))
        return self.to_world(q, ca.vertcat(*out))


class NoContact(ContactModel):
    """No ground contact at all (robots without contact sites, flight-only problems)."""

    name = "none"

    def forces(self, q, v, z):
        return ca.SX.zeros(3 * self.nc)
