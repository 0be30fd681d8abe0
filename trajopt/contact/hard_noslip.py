"""``hard_noslip``: complementarity contact without sliding (report, "Hard contacts").

Per contact the forces are decision variables (the report's augmented control),
z = (λ_n, λ_t per tangential axis) / W, and

    Φ(q) ≥ 0,  λ_n ≥ 0,  Φ λ_n = 0                       (normal: no penetration, no pull)
    Υ_t λ_n = 0,  Φ λ_t = 0,  μ λ_n − λ_t ≥ 0,  μ λ_n + λ_t ≥ 0   (no sliding in contact)

with Υ_t the foot's tangential velocity. In 3D the friction square (x, y independent).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from trajopt.contact.base import HardContact


class HardNoSlip(HardContact):
    name = "hard_noslip"

    @property
    def per_contact(self) -> int:
        return 1 + len(self.axes)

    def bounds(self):
        lb = np.full(self.n_vars, -np.inf)
        ub = np.full(self.n_vars, np.inf)
        lb[:: self.per_contact] = 0.0  # λ_n ≥ 0
        return lb, ub

    def _split(self, z, c):
        base = c * self.per_contact
        return z[base], [z[base + 1 + i] for i in range(len(self.axes))]

    normal_and_tangential = _split

    def set_tangential(self, z, base, i, ft):
        z[base + 1 + i] = ft

    def inequalities(self, q, v, z):
        gaps, _ = self.gap_and_velocity(q, v)
        g = []
        for c in range(self.nc):
            ln, lts = self._split(z, c)
            mu = self.robot.contacts[c].mu
            g.append(gaps[c])
            for lt in lts:
                g += [mu * ln - lt, mu * ln + lt]
        return ca.vertcat(*g)

    def gap_row(self, c):
        return c * (1 + 2 * len(self.axes))

    def fixed_schedule(self, ineq, z, friction=True):  # no sliding to fix
        eq, zero, keep = [], [], []
        for c in range(self.nc):
            if self.in_flight(ineq, z, c):  # λ_n = 0, hence λ_t = 0 by the cone
                zero.append(c * self.per_contact)
            else:  # Φ = 0, so Φ λ_t = 0; ±Υ_t λ_n ≤ ε stay (no sliding under a load)
                eq.append(self.gap_row(c))
                first = c * (1 + 4 * len(self.axes)) + 1
                keep += [first + 4 * i + j for i in range(len(self.axes)) for j in (0, 1)]
        return eq, zero, keep

    def products(self, q, v, z):
        gaps, vels = self.gap_and_velocity(q, v)
        p = []
        for c in range(self.nc):
            ln, lts = self._split(z, c)
            p.append(gaps[c] * ln)
            for axis, lt in zip(self.axes, lts):
                slip = vels[c][axis] * ln
                stick = gaps[c] * lt
                p += [slip, -slip, stick, -stick]  # |Υ_t λ_n| ≤ ε, |Φ λ_t| ≤ ε
        return ca.vertcat(*p)
