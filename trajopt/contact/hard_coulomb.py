"""``hard_coulomb``: complementarity contact with Coulomb friction, sliding allowed.

The report's equivalent formulation with the helper variable γ (a bound on the sliding
speed), per contact and per tangential axis (friction square in 3D), all scaled by W:

    λ_t⁺, λ_t⁻, γ ≥ 0
    μ λ_n − λ_t⁺ − λ_t⁻ ≥ 0,   γ + Υ_t ≥ 0,   γ − Υ_t ≥ 0
    (μ λ_n − λ_t⁺ − λ_t⁻) γ = 0,   (γ + Υ_t) λ_t⁺ = 0,   (γ − Υ_t) λ_t⁻ = 0

plus the normal conditions Φ ≥ 0, λ_n ≥ 0, Φ λ_n = 0. The friction force is
λ_t = λ_t⁺ − λ_t⁻: when the foot slides forward (Υ_t > 0), γ = Υ_t and λ_t = −μ λ_n.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from trajopt.contact.base import HardContact


class HardCoulomb(HardContact):
    name = "hard_coulomb"

    @property
    def per_contact(self) -> int:
        return 1 + 3 * len(self.axes)

    def bounds(self):
        return np.zeros(self.n_vars), np.full(self.n_vars, np.inf)

    def _split(self, z, c):
        base = c * self.per_contact
        triples = [(z[base + 1 + 3 * i], z[base + 2 + 3 * i], z[base + 3 + 3 * i]) for i in range(len(self.axes))]
        return z[base], triples

    def set_tangential(self, z, base, i, ft):
        """λ_t split into its positive and negative parts; γ left at 0 (no sliding guessed)."""
        z[base + 1 + 3 * i] = max(ft, 0.0)
        z[base + 2 + 3 * i] = max(-ft, 0.0)

    def normal_and_tangential(self, z, c):
        ln, triples = self._split(z, c)
        return ln, [lp - lm for lp, lm, _ in triples]

    def inequalities(self, q, v, z):
        gaps, vels = self.gap_and_velocity(q, v)
        g = []
        for c in range(self.nc):
            ln, triples = self._split(z, c)
            mu = self.robot.contacts[c].mu
            g.append(gaps[c])
            for axis, (lp, lm, gamma) in zip(self.axes, triples):
                g += [mu * ln - lp - lm, gamma + vels[c][axis], gamma - vels[c][axis]]
        return ca.vertcat(*g)

    def gap_row(self, c):
        return c * self.per_contact  # z, the inequalities and the products share one layout

    def fixed_schedule(self, ineq, z, friction=True):
        eq, zero, keep = [], [], []
        for c in range(self.nc):
            base = c * self.per_contact
            if self.in_flight(ineq, z, c):  # λ_n = 0, hence λ_t⁺ = λ_t⁻ = 0; γ stays free (≥ |Υ|)
                zero += [base] + [base + 1 + 3 * i + j for i in range(len(self.axes)) for j in (0, 1)]
                continue
            eq.append(base)  # stance: Φ = 0
            if not friction:  # the friction pairs stay complementarity constraints
                keep += list(range(base + 1, base + self.per_contact))
                continue
            for i in range(len(self.axes)):
                k = base + 1 + 3 * i  # rows k, k+1, k+2: cone, γ + Υ, γ − Υ; z k, k+1, k+2: λ⁺, λ⁻, γ
                if z[k + 2] > ineq[k]:  # sliding (γ > 0): each slip pair by its smaller factor
                    tight = [row for row, lam in ((k + 1, k), (k + 2, k + 1)) if ineq[row] <= z[lam]]
                    eq += tight
                    zero += [lam for row, lam in ((k + 1, k), (k + 2, k + 1)) if row not in tight]
                    if tight:  # γ = |Υ| and the force on the cone's edge, against the slip
                        eq.append(k)
                    else:  # no friction, so no normal force (μ λ_n = λ⁺ + λ⁻ on the edge); γ free
                        zero.append(base)
                else:  # sticking: γ = 0, so Υ = 0 by γ ± Υ ≥ 0; λ⁺, λ⁻ free inside the cone
                    zero.append(k + 2)
        return eq, zero, keep

    def products(self, q, v, z):
        gaps, vels = self.gap_and_velocity(q, v)
        p = []
        for c in range(self.nc):
            ln, triples = self._split(z, c)
            mu = self.robot.contacts[c].mu
            p.append(gaps[c] * ln)
            for axis, (lp, lm, gamma) in zip(self.axes, triples):
                slip = vels[c][axis]
                p += [(mu * ln - lp - lm) * gamma, (gamma + slip) * lp, (gamma - slip) * lm]
        return ca.vertcat(*p)
