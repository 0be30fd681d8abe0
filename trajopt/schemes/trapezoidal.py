"""Trapezoidal rule: ζ = x_{k+1} − x_k − ΔT_k/2 [f_k + f_{k+1}]. Second order."""
from __future__ import annotations

from trajopt.schemes.base import Scheme, _locate


class Trapezoidal(Scheme):
    name = "trapezoidal"
    order = 2

    def defects(self, x_k, x_k1, f_k, f_k1, h, x_c=None, f_c=None):
        return [x_k1 - x_k - h / 2 * (f_k + f_k1)]

    def interpolate(self, t_nodes, q, v, a, u, u_mid, t):
        """Quadratic state (its derivative linear between f_k and f_{k+1}); linear control."""
        k, s, h = _locate(t_nodes, t)
        s2, hh = s[:, None], h[:, None]
        quad = lambda y, d: y[k] + d[k] * s2 * hh + (d[k + 1] - d[k]) * s2**2 * hh / 2
        lin = lambda y: y[k] + s2 * (y[k + 1] - y[k])
        return quad(q, v), quad(v, a), lin(u)
