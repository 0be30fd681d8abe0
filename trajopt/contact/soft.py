"""``soft``: the report's continuously differentiable contact model ("Soft contacts").

Normal force (a smoothed linear spring with an if-then, approached by a softplus):

    λ_n(Φ) = f0 · log2(1 + 2^(−κ Φ / f0))

which tends to −κ Φ in penetration (Φ ≪ 0), equals f0 at Φ = 0 and decays over a length
f0/κ above the ground. Friction (a smoothed Coulomb law), per tangential axis — in 3D
the report's friction square treats x and y independently:

    λ_t = −μ λ_n tanh(Υ_t / Υ̂)

``f0`` (N), ``κ`` (N/m) and ``Υ̂`` (m/s) come from the MJCF's custom numeric
``soft_contact``; μ is the foot–floor friction of the MJCF. The forces are explicit
functions of the state, so the model adds no decision variables.
"""
from __future__ import annotations

import math

import casadi as ca

from trajopt.contact.base import ContactModel


class SoftContact(ContactModel):
    name = "soft"
    hard = False

    def __init__(self, robot):
        super().__init__(robot)
        if robot.soft_params is None:
            raise ValueError(f"{robot.robot} has no custom numeric 'soft_contact' (f0 kappa upsilon_hat) in its MJCF")
        self.f0 = float(robot.soft_params["f0"])
        self.kappa = float(robot.soft_params["kappa"])
        self.upsilon_hat = float(robot.soft_params["upsilon_hat"])

    def normal_force(self, gap):
        """λ_n(Φ) = f0 log2(1 + 2^(−κΦ/f0)), N."""
        return self.f0 * ca.log1p(2 ** (-self.kappa * gap / self.f0)) / math.log(2)

    def forces(self, q, v, z):
        gaps, vels = self.gap_and_velocity(q, v)
        out = []
        for c in range(self.nc):
            mu = self.robot.contacts[c].mu
            fn = self.normal_force(gaps[c])
            f = [0, 0, fn]
            for axis in self.axes:
                f[axis] = -mu * fn * ca.tanh(vels[c][axis] / self.upsilon_hat)
            out.append(ca.vertcat(*f))
        return ca.vertcat(*out)
