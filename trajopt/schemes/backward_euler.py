"""Backward (implicit) Euler: ζ = x_{k+1} − x_k − ΔT_k f(x_{k+1}, u_{k+1}). First order.

With hard contacts it approximates inelastic collisions (report, "Approximation of
inelastic collisions"): the impulse over an interval is M(q_{k+1})(v_{k+1} − v_k) =
ΔT_k(−h + Sᵀτ + J_cᵀλ)_{k+1}, and λ_{k+1} complementary to Φ(q_{k+1}) stops the normal
velocity of a foot that lands within one step.
"""
from __future__ import annotations

from trajopt.schemes.base import Scheme, _locate


class BackwardEuler(Scheme):
    name = "backward_euler"
    order = 1

    def defects(self, x_k, x_k1, f_k, f_k1, h, x_c=None, f_c=None):
        return [x_k1 - x_k - h * f_k1]

    def quadrature(self, L_k, L_k1, h, L_c=None):
        return h * L_k1  # right rectangle

    def interpolate(self, t_nodes, q, v, a, u, u_mid, t):
        """Linear state; the control of node k+1 acts over (t_k, t_{k+1}]."""
        k, s, _ = _locate(t_nodes, t)
        lin = lambda y: y[k] + s[:, None] * (y[k + 1] - y[k])
        hold = u[k + 1].copy()
        hold[s <= 0.0] = u[k][s <= 0.0]
        return lin(q), lin(v), hold
