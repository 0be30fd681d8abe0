"""Forward (explicit) Euler: ζ = x_{k+1} − x_k − ΔT_k f(x_k, u_k). First order.

Explicit Euler is only stable for ΔT ω < 2 on an oscillation of frequency ω; the stiff
soft contact (foot on a κ = 1e4 N/m ground: ω ≈ 110 rad/s) needs ΔT < 18 ms, so the
command line uses twice the task's default nodes with this scheme (measured on the
planar hop: IPOPT reports it infeasible at N = 25; N = 50 and 100 solve).
"""
from __future__ import annotations

from trajopt.schemes.base import Scheme, _locate


class ForwardEuler(Scheme):
    name = "forward_euler"
    order = 1
    default_node_factor = 2

    def defects(self, x_k, x_k1, f_k, f_k1, h, x_c=None, f_c=None):
        return [x_k1 - x_k - h * f_k]

    def quadrature(self, L_k, L_k1, h, L_c=None):
        return h * L_k  # left rectangle, consistent with the explicit step

    def interpolate(self, t_nodes, q, v, a, u, u_mid, t):
        """Linear state; the control is held from node k over [t_k, t_{k+1}) (zero-order hold)."""
        k, s, _ = _locate(t_nodes, t)
        lin = lambda y: y[k] + s[:, None] * (y[k + 1] - y[k])
        hold = u[k].copy()
        hold[s >= 1.0] = u[k + 1][s >= 1.0]
        return lin(q), lin(v), hold
