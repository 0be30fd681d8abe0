"""``soft``: the report's continuously differentiable contact model ("Soft contacts").

Normal force (a smoothed linear spring with an if-then, approached by a softplus):

    λ_n(Φ) = f0 · log2(1 + 2^(−κ Φ / f0))

which tends to −κ Φ in penetration (Φ ≪ 0), equals f0 at Φ = 0 and decays over a length
f0/κ above the ground. Friction (a smoothed Coulomb law), per tangential axis — in 3D
the report's friction square treats x and y independently:

    λ_t = −μ λ_n tanh(Υ_t / Υ̂)

Dissipation (our addition; off when the MJCF has no ``soft_contact_damping``). The report's
law is a pure spring: a landing foot gets its energy back, which a plan then uses as a free
trampoline that MuJoCo's critically damped contact does not offer. With a Hunt–Crossley
factor of the foot's normal velocity ż (m/s) and ``c`` (s/m) from the MJCF numeric
``soft_contact_damping``,

    λ_n(Φ, ż) = λ_n(Φ) · h(1 − c ż) / h(1),   h(y) = (y + √(y² + δ²)) / 2,  δ = 0.1

h is a smooth max(y, 0): approaching the ground (ż < 0) the force grows by c·|ż|, leaving it
(ż > 1/c) it fades to zero instead of pulling; a foot at rest feels the report's λ_n(Φ)
exactly. The ``smooth`` simulator variant applies the same law (envs.contact_variants).

``f0`` (N), ``κ`` (N/m) and ``Υ̂`` (m/s) come from the MJCF's custom numeric
``soft_contact``; μ is the foot–floor friction of the MJCF. The forces are explicit
functions of the state, so the model adds no decision variables.
"""
from __future__ import annotations

import math

import casadi as ca

from assets.mjcf_spec import DISSIPATION_SMOOTHING
from trajopt.contact.base import ContactModel


_H1 = 0.5 * (1 + math.sqrt(1 + DISSIPATION_SMOOTHING**2))


def _smooth_relu(y):
    return 0.5 * (y + ca.sqrt(y * y + DISSIPATION_SMOOTHING**2))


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
        self.dissipation = float(robot.soft_params.get("dissipation", 0.0))
        self.stable_softplus = False  # True once set_constants replaced the MJCF's constants

    #: the constants the transcription may turn into NLP parameters (a stiffness continuation)
    stiffness_parameters = ("f0", "kappa")

    def set_constants(self, f0: float, kappa: float, upsilon_hat: float, dissipation: float | None = None) -> None:
        """Replace the MJCF's constants (a stiffness stage of ``trajopt.solve``, or an audit of
        its plan); numbers or CasADi symbols (NLP parameters)."""
        self.f0, self.kappa, self.upsilon_hat = f0, kappa, upsilon_hat
        self.stable_softplus = True
        if dissipation is not None:
            self.dissipation = dissipation

    def constants(self) -> dict:
        """The constants in use, as numbers (for a plan's meta)."""
        return {"f0": float(self.f0), "kappa": float(self.kappa), "upsilon_hat": float(self.upsilon_hat),
                "dissipation": float(self.dissipation)}

    def normal_force(self, gap):
        """λ_n(Φ) = f0 log2(1 + 2^(−κΦ/f0)), N.

        With the MJCF's constants, in that textbook form (the plans of the default solve stay
        bit for bit what they were: the hop's soft NLP has several local optima, and a change
        of rounding moved it to one the MPC test does not land). With constants set by
        :meth:`set_constants` (a stiffness stage, or the audit of its plan) as f0 softplus(y)/ln 2,
        y = −κΦ ln2/f0, softplus(y) = max(y, 0) + log1p(e^(−|y|)): no overflow when a stiff
        stage meets the previous stage's penetration (2^(κ|Φ|/f0) = inf)."""
        if not self.stable_softplus:
            return self.f0 * ca.log1p(2 ** (-self.kappa * gap / self.f0)) / math.log(2)
        y = -self.kappa * gap * math.log(2) / self.f0
        return self.f0 * (ca.fmax(y, 0) + ca.log1p(ca.exp(-ca.fabs(y)))) / math.log(2)

    def forces(self, q, v, z):
        gaps, vels = self.gap_and_velocity(q, v)
        out = []
        for c in range(self.nc):
            mu = self.robot.contacts[c].mu
            fn = self.normal_force(gaps[c])
            if self.dissipation:
                fn = fn * _smooth_relu(1 - self.dissipation * vels[c][2]) / _H1
            f = [0, 0, fn]
            for axis in self.axes:
                f[axis] = -mu * fn * ca.tanh(vels[c][axis] / self.upsilon_hat)
            out.append(ca.vertcat(*f))
        return self.to_world(q, ca.vertcat(*out))
