"""Hermite-Simpson collocation in separated form (midpoint state and control are variables).

The report's table prints the Simpson defect as ΔT/6 [f_k + f_c + f_{k+1}]; that is a
typo. The rule implemented here is the correct one (Betts; Kelly 2017):

    x_c = (x_k + x_{k+1})/2 + ΔT/8 (f_k − f_{k+1})         (Hermite interpolation)
    x_{k+1} = x_k + ΔT/6 (f_k + 4 f_c + f_{k+1})            (Simpson quadrature)

with f_c = f(x_c, u_c). Fourth order in the state. The solution between nodes is the
cubic Hermite polynomial through (x_k, f_k) and (x_{k+1}, f_{k+1}) — it passes through
x_c by the first constraint — and the control is the quadratic through u_k, u_c, u_{k+1}.
"""
from __future__ import annotations

import numpy as np

from trajopt.schemes.base import Scheme, _locate, hermite_cubic


class HermiteSimpson(Scheme):
    name = "hermite_simpson"
    uses_midpoint = True
    order = 4

    def defects(self, x_k, x_k1, f_k, f_k1, h, x_c=None, f_c=None):
        return [x_c - (x_k + x_k1) / 2 - h / 8 * (f_k - f_k1),
                x_k1 - x_k - h / 6 * (f_k + 4 * f_c + f_k1)]

    def quadrature(self, L_k, L_k1, h, L_c=None):
        return h / 6 * (L_k + 4 * L_c + L_k1)

    def interpolate(self, t_nodes, q, v, a, u, u_mid, t):
        k, s, h = _locate(t_nodes, t)
        q_t = hermite_cubic(q[k], q[k + 1], v[k], v[k + 1], s, h)
        v_t = hermite_cubic(v[k], v[k + 1], a[k], a[k + 1], s, h)
        if u_mid is None:
            u_t = u[k] + s[:, None] * (u[k + 1] - u[k])
        else:  # Lagrange quadratic through s = 0, 1/2, 1
            s2 = s[:, None]
            u_t = (2 * (s2 - 0.5) * (s2 - 1) * u[k] - 4 * s2 * (s2 - 1) * u_mid[k]
                   + 2 * s2 * (s2 - 0.5) * u[k + 1])
        return q_t, v_t, np.asarray(u_t)
