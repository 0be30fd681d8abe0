"""Direct transcription of a ``Problem`` with a ``Scheme`` into a CasADi NLP (report eq. 2).

Decision variables, stagewise (node k, then its interval's midpoint for Hermite-Simpson):

    y = { x_k = (q_k, v_k), a_k, u_k, z_k, [x_c, a_c, u_c, z_c], [ΔT_k] }

``a`` are the accelerations and ``z`` the contact model's own variables (hard contacts:
the scaled contact forces, the report's augmented control). Dynamics are imposed in the
implicit form at every point,

    M(q) a + bias(q, v) − passive(q, v) − actuator(q, v, u) − stop(q, v) − J_c(q)ᵀ λ = 0,

which equals the report's ẋ = f(x, u, λ) with f = (v, a) but needs no inverse of M and
keeps the NLP sparse; the scheme's defects ζ then link the points with f = (v, a).

Complementarity products p ≤ 0 of hard contacts are relaxed to p ≤ ε (``relaxed``, ε is
an NLP parameter driven to ~1e-6 by homotopy) or to p ≤ s with a slack s ≥ 0 penalised
by ρ·Σs in the cost (``penalty``, the elastic mode).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from trajopt.problem import Problem
from trajopt.schemes.base import Scheme

COMPLEMENTARITY_MODES = ("relaxed", "penalty")
#: where a hard contact's force may act under Hermite-Simpson (whose interpolant spreads a
#: point's force over both adjacent intervals: cubic state, quadratic acceleration):
#: ``stance`` (default) — a force at a point needs the foot on the ground at the neighbouring
#: points too: at an interval midpoint, the gaps of the interval's two nodes; at a node, the
#: gaps of its two neighbour nodes and of its two intervals' midpoints (each a product
#: Φ λ_n / W ≤ ε, like the point's own). Forces then act only inside stance, never in a
#: touch-down or lift-off interval, so the interpolated foot carries no force in the air;
#: ``midpoints`` — the midpoint condition only; ``free`` — each point's own complementarity only
#: (the formulation before 2026-12). Measured on the planar hop (audit, contact force on a foot
#: > 5 mm above the ground / unexplained flight Δv_com): noslip free 953 N / 1.08 m/s, midpoints
#: 257 N / 0.23 m/s, stance 5e-4 N / 0.003 m/s; Coulomb free 860 N / 1.06 m/s, midpoints 420 N /
#: 0.24 m/s, stance 2e-3 N / 0.004 m/s.
CONTACT_TIE_MODES = ("stance", "midpoints", "free")
#: hard contacts on terrain (assets.terrain, a scene with boxes): the feet must also clear the
#: ground at these fractions of every interval, on the scheme's own interpolant of q (the
#: Hermite cubic for Hermite-Simpson, linear otherwise). Nodes and midpoints alone let a plan
#: climb a 10-cm step within one interval with the foot on the ground at both ends, the cubic
#: between them cutting the step's edge by 2.4 cm (measured, step_up hard_noslip).
TERRAIN_SAMPLES = (0.25, 0.75)


def check_max_penetration(contact: str, depth: float | None) -> None:
    """ValueError unless ``depth`` (m) is None, or ≥ 0 with the soft contact model."""
    if depth is not None and not (contact == "soft" and depth >= 0):
        raise ValueError(f"max_penetration applies to the soft contact model and must be ≥ 0 m, got {depth!r} with {contact}")


#: accelerations enter the NLP divided by this (m/s², rad/s²): keeps the variables O(1)
ACCEL_SCALE = 10.0


@dataclass
class _Block:
    """Index ranges of one transcription point's variables inside y."""

    x: slice
    a: slice
    u: slice
    z: slice
    s: slice | None = None


class Transcription:
    """The NLP for ``problem`` transcribed by ``scheme``.

    Attributes:
        nlp: dict with ``x`` (decision vector y), ``f`` (cost), ``g`` (constraints), ``p``
            (ε, contact parameters, x_goal: :meth:`parameter_values`).
        lbx, ubx, lbg, ubg: bounds, numpy arrays.
        nodes, mids: per node / per interval midpoint, the ``_Block`` of indices.
    """

    def __init__(self, problem: Problem, scheme: Scheme, complementarity: str = "relaxed",
                 penalty_weight: float = 1e3, symbolic: str = "SX", contact_ties: str = "stance",
                 midpoint_rate: bool = False, contact_parameters: bool = False,
                 max_penetration: float | None = None, goal_parameter: bool = False):
        if complementarity not in COMPLEMENTARITY_MODES:
            raise ValueError(f"unknown complementarity mode {complementarity!r}; allowed: {', '.join(COMPLEMENTARITY_MODES)}")
        self.problem, self.scheme = problem, scheme
        self.mode = complementarity
        self.midpoint_rate = midpoint_rate  # False: the rate term between nodes only (before 2026-12)
        # soft contact: f0, κ as NLP parameters (a stiffness continuation); else the MJCF's numbers
        self.contact_parameters = contact_parameters
        terrain = getattr(problem.robot, "terrain", None)
        #: non-penetration samples between the nodes (TERRAIN_SAMPLES): hard contacts on terrain
        self.terrain_samples = bool(problem.contact.hard and terrain is not None and not terrain.flat)
        #: soft contact: the feet may sink at most this deep (m) at every point and at the
        #: TERRAIN_SAMPLES fractions of every interval (None: unbounded, the report's model)
        check_max_penetration(problem.contact.name, max_penetration)
        self.max_penetration = max_penetration
        if contact_ties not in CONTACT_TIE_MODES:
            raise ValueError(f"unknown contact tie mode {contact_ties!r}; allowed: {', '.join(CONTACT_TIE_MODES)}")
        self.tie_midpoints = (contact_ties in ("midpoints", "stance") and scheme.uses_midpoint
                              and problem.contact.hard and problem.robot.nc > 0)
        self.tie_nodes = self.tie_midpoints and contact_ties == "stance"
        if symbolic not in ("SX", "MX"):
            raise ValueError(f"symbolic must be 'SX' or 'MX', got {symbolic!r}")
        # SX (default): every point's dynamics inlined into one expression graph. MX: the
        # textbook graph of calls to the point function (benchmark baseline only).
        self.sym = ca.SX if symbolic == "SX" else ca.MX
        self.penalty_weight = penalty_weight
        r = problem.robot
        self.nx, self.nv, self.nu = r.nx, r.nv, r.nu
        self.nz = problem.contact.n_vars
        half = (problem.u_upper - problem.u_lower) / 2
        self.u_scale = np.where(np.isfinite(half) & (half > 0), half, 1.0)
        self._point = self._point_function()
        self.n_products = self._point.size1_out(3)
        self._tie = self._tie_function() if self.tie_midpoints else None
        self.n_tie = self._tie.size1_out(0) if self._tie is not None else 0
        self._w, self._lbw, self._ubw, self._scale = [], [], [], []
        self._size = 0
        self._g, self._lbg, self._ubg = [], [], []
        self._g_kind = []
        # where each point's contact rows sit in g, and each tie's rows (schedule_bounds)
        self.point_rows: list[tuple[_Block, int, int]] = []  # (point, first inequality row, first product row)
        self.tie_rows: list[tuple[tuple, _Block]] = []  # (the 2 gap points, force point) per tie
        self.eps = self.sym.sym("eps")
        # the contact model's parameters (soft: f0, κ), set per solve stage; unpack and the
        # initial guess use pc_value, the values of the stage that produced the solution
        self.pc = self.sym.sym("pc", self._point.size1_in(5))
        self.pc_value = self.contact_parameters_default()
        # goal_parameter: the goal state of the cost as an NLP parameter. Every task of one
        # structure (robot, scheme, nodes, weights, ...) then has the same NLP, whose IPOPT
        # solver (the derivative generation, most of a build) trajopt.solve builds once per
        # process. Off by default: with the goal's numbers in the graph CasADi sums the cost in
        # another order, and that rounding moves the planar hop's soft plan to another local
        # optimum (measured: cost 5.728 against 5.711, 255 against 249 iterations)
        self.goal_parameter = goal_parameter
        self.x_goal = self.sym.sym("x_goal", self.nx if goal_parameter else 0)
        self._build()

    # ------------------------------------------------------------------ building blocks
    def _point_function(self) -> ca.Function:
        """(q, v, a, u, z, pc) ↦ (dynamics residual, forces, inequalities, products, f_ext);
        pc are the contact model's NLP parameters (soft: f0 in N, κ in N/m; else none)."""
        r, c = self.problem.robot, self.problem.contact
        q, v, a = ca.SX.sym("q", r.nq), ca.SX.sym("v", r.nv), ca.SX.sym("a", r.nv)
        u, z = ca.SX.sym("u", r.nu), ca.SX.sym("z", c.n_vars)
        stiffness = getattr(c, "stiffness_parameters", None) if self.contact_parameters else None
        pc = ca.SX.sym("pc", 2 if stiffness is not None else 0)
        if stiffness is not None:
            values, stable = c.constants(), c.stable_softplus
            c.set_constants(pc[0], pc[1], values["upsilon_hat"])
        F = c.forces(q, v, z)
        if stiffness is not None:
            c.set_constants(values["f0"], values["kappa"], values["upsilon_hat"])
            c.stable_softplus = stable
        f_ext = r.stop(q, v)
        if r.nc:
            f_ext = f_ext + r.site_jac(q).T @ F
        # residual scaled by the robot's weight: O(1) rows help the NLP solver's conditioning
        res = r.inverse_residual(q, v, a, u, f_ext) / r.weight
        outputs = ca.cse([res, F, c.inequalities(q, v, z), c.products(q, v, z), f_ext])  # measured −15 % nodes
        return ca.Function("point", [q, v, a, u, z, pc], outputs,
                           ["q", "v", "a", "u", "z", "pc"], ["residual", "forces", "ineq", "products", "f_ext"])

    def free_end_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) with the last node's accelerations unbounded: the rest continuation's
        free-end stages (trajopt.solve), before a_N is bounded to zero."""
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        lbx[self.nodes[-1].a], ubx[self.nodes[-1].a] = -np.inf, np.inf
        return lbx, ubx

    def parameter_values(self, eps: float, pc: np.ndarray | None = None) -> np.ndarray:
        """The NLP's parameter vector p = (ε, contact parameters[, x_goal]): ε in scaled units
        (m, m/s), ``pc`` as :meth:`contact_parameters_default` (default: those), the problem's
        goal state if ``goal_parameter``."""
        pc = self.contact_parameters_default() if pc is None else np.asarray(pc, dtype=float)
        goal = self.problem.x_goal if self.goal_parameter else np.zeros(0)
        return np.concatenate([[float(eps)], pc, goal])

    def contact_parameters_default(self) -> np.ndarray:
        """(n_pc,) the contact model's NLP parameters as the MJCF sets them (soft: f0, κ)."""
        c = self.problem.contact
        if getattr(c, "stiffness_parameters", None) is None or not self.contact_parameters:
            return np.zeros(0)
        return np.array([c.constants()["f0"], c.constants()["kappa"]])

    def _tie_function(self) -> ca.Function:
        """(q_k, q_k+1, z_c) ↦ (2 nc,) products Φ(q_k) λ_n,c / W and Φ(q_k+1) λ_n,c / W, m."""
        r, c = self.problem.robot, self.problem.contact
        q0, q1, z = ca.SX.sym("q0", r.nq), ca.SX.sym("q1", r.nq), ca.SX.sym("z", c.n_vars)
        g0, g1 = c.gaps(q0), c.gaps(q1)
        prods = []
        for i in range(r.nc):
            ln = c.normal_and_tangential(z, i)[0]
            prods += [g0[i] * ln, g1[i] * ln]
        return ca.Function("tie", [q0, q1, z], [ca.vertcat(*prods)], ["q0", "q1", "z"], ["products"])

    def _rate_cost(self, u0, u1, uc, h):
        """Σ_i R_rate,i ∫ u̇_i² dt over one interval, by differences: (u1 − u0)²/h, or with a
        midpoint control over both half intervals, (uc − u0)²/(h/2) + (u1 − uc)²/(h/2) — the same
        for a control linear in t, but a midpoint control that chatters against its nodes is
        paid for. Before, u_c was free of the rate term: measured u = −20, +20, −20 N m at node,
        midpoint, node in the planar hop's first flight, whose CoM then drifted 0.61 mm from its
        ballistic line on the interpolant (0.26 mm with ``midpoint_rate``). Off by default: it
        moves the soft hop to another local optimum, one that MPC under ``mujoco`` does not land
        (tests/test_validate.py: fallen, 4 cm from the goal, where the default plan lands 2 mm)."""
        Rr = ca.DM(self.problem.R_rate)
        if uc is None or not self.midpoint_rate:
            du = u1 - u0
            return ca.dot(Rr * du, du) / h
        d0, d1 = uc - u0, u1 - uc
        return (ca.dot(Rr * d0, d0) + ca.dot(Rr * d1, d1)) / (h / 2)

    def _node_tie_points(self, k):
        """((neighbour nodes), (midpoints of its two intervals)) whose gaps node k's force is tied
        to (an end node uses its one neighbour twice)."""
        N = len(self.nodes)
        return ((self.nodes[max(k - 1, 0)], self.nodes[min(k + 1, N - 1)]),
                (self.mids[max(k - 1, 0)], self.mids[min(k, N - 2)]))

    def _node_tie(self, w, k, b):
        """Products of node k's normal force with the gaps at its ``_node_tie_points``."""
        nv = self.nv
        return ca.vertcat(*[self._tie(w[p0.x][:nv], w[p1.x][:nv], w[b.z]) for p0, p1 in self._node_tie_points(k)])

    def _var(self, name, n, lb, ub, scale=1.0) -> slice:
        """Append n decision variables y = value / scale; returns their index range."""
        scale = np.broadcast_to(np.asarray(scale, float), (n,)).copy()
        sym = self.sym.sym(name, n)
        self._w.append(sym)
        self._scale.append(scale)
        self._lbw.append(np.broadcast_to(np.asarray(lb, float), (n,)) / scale)
        self._ubw.append(np.broadcast_to(np.asarray(ub, float), (n,)) / scale)
        sl = slice(self._size, self._size + n)
        self._size += n
        return sl

    def _con(self, expr, lb, ub, kind):
        n = expr.shape[0]
        if n == 0:
            return
        self._g.append(expr)
        self._lbg.append(np.broadcast_to(np.asarray(lb, float), (n,)).copy())
        self._ubg.append(np.broadcast_to(np.asarray(ub, float), (n,)).copy())
        self._g_kind += [kind] * n

    @property
    def _n_g(self) -> int:
        return len(self._g_kind)

    def _point_vars(self, tag: str, first: bool = False, last: bool = False) -> _Block:
        p = self.problem
        lo, hi = p.x_lower.copy(), p.x_upper.copy()
        if first:
            lo, hi = p.x0, p.x0
        x = self._var(f"x{tag}", self.nx, lo, hi)
        a_bound = 0.0 if (last and p.end_at_rest) else np.inf  # a static equilibrium at the end
        a = self._var(f"a{tag}", self.nv, -a_bound, a_bound, ACCEL_SCALE)
        u = self._var(f"u{tag}", self.nu, p.u_lower, p.u_upper, self.u_scale)
        zl, zu = p.contact.bounds()
        z = self._var(f"z{tag}", self.nz, zl, zu)
        s = None
        if self.mode == "penalty" and self.n_products:
            s = self._var(f"s{tag}", self.n_products, 0.0, np.inf)
        return _Block(x, a, u, z, s)

    # ------------------------------------------------------------------ the NLP
    def _build(self) -> None:
        p, scheme = self.problem, self.scheme
        N = p.nodes
        self.nodes, self.mids, self.dt_index, self.tie_slacks = [], [], [], []
        for k in range(N):
            self.nodes.append(self._point_vars(f"_{k}", first=(k == 0), last=(k == N - 1)))
            if k < N - 1:
                if scheme.uses_midpoint:
                    self.mids.append(self._point_vars(f"_c{k}"))
                if self.tie_midpoints and self.mode == "penalty":
                    self.tie_slacks.append(self._var(f"st_{k}", self.n_tie, 0.0, np.inf))
                if p.variable_dt:
                    lo, hi = p.dt_range
                    self.dt_index.append(self._var(f"dt_{k}", 1, lo * p.h_nominal, hi * p.h_nominal))
        self.node_tie_slacks = ([self._var(f"sn_{k}", 2 * self.n_tie, 0.0, np.inf) for k in range(N)]
                                if self.tie_nodes and self.mode == "penalty" else [])
        self.scale = np.concatenate(self._scale)
        self.w = ca.vertcat(*self._w)
        w = self.w * ca.DM(self.scale)  # physical values of the decision variables

        def f_of(b):
            return ca.vertcat(w[b.x][self.nv:], w[b.a])

        def point_outputs(b):
            x = w[b.x]
            return self._point(x[: self.nv], x[self.nv:], w[b.a], w[b.u], w[b.z], self.pc)

        def add_point_constraints(b):
            res, _, ineq, prod, _ = point_outputs(b)
            self._con(res, 0.0, 0.0, "dynamics")
            ineq_row = self._n_g
            self._con(ineq, 0.0, np.inf, "contact")
            if self.max_penetration is not None:
                self._con(self.problem.contact.gaps(w[b.x][: self.nv]), -self.max_penetration, np.inf, "penetration")
            if self.n_products:
                self.point_rows.append((b, ineq_row, self._n_g))
                if self.mode == "relaxed":
                    self._con(prod - self.eps, -np.inf, 0.0, "complementarity")
                else:
                    self._con(prod - w[b.s], -np.inf, 0.0, "complementarity")

        Qd, xg = ca.DM(p.Q), self.x_goal if self.goal_parameter else ca.DM(p.x_goal)
        Rd = ca.DM(p.R)

        def running(b):
            e = w[b.x] - xg
            uu = w[b.u]
            return ca.dot(Qd * e, e) + ca.dot(Rd * uu, uu)

        cost = 0
        for k in range(N):
            add_point_constraints(self.nodes[k])
            if k < N - 1:
                b0, b1 = self.nodes[k], self.nodes[k + 1]
                h = w[self.dt_index[k]] if p.variable_dt else p.h_nominal
                mid = self.mids[k] if scheme.uses_midpoint else None
                if mid is not None:
                    add_point_constraints(mid)
                    if self._tie is not None:
                        tie = self._tie(w[b0.x][: self.nv], w[b1.x][: self.nv], w[mid.z])
                        self.tie_rows.append(((b0, b1), mid))
                        if self.mode == "relaxed":
                            self._con(tie - self.eps, -np.inf, 0.0, "complementarity")
                        else:
                            self._con(tie - w[self.tie_slacks[k]], -np.inf, 0.0, "complementarity")
                if self.terrain_samples:
                    self._con(self._between_gaps(w[b0.x], w[b1.x], h, scheme), 0.0, np.inf, "contact")
                elif self.max_penetration is not None:
                    self._con(self._between_gaps(w[b0.x], w[b1.x], h, scheme), -self.max_penetration, np.inf, "penetration")
                x_c = w[mid.x] if mid else None
                f_c = f_of(mid) if mid else None
                for d in scheme.defects(w[b0.x], w[b1.x], f_of(b0), f_of(b1), h, x_c, f_c):
                    self._con(d, 0.0, 0.0, "defect")
                cost += scheme.quadrature(running(b0), running(b1), h, running(mid) if mid else None)
                cost += self._rate_cost(w[b0.u], w[b1.u], w[mid.u] if mid else None, h)
        t_nodes = self.node_times()
        for tw, values, tol in p.waypoints:  # pass within tol of each waypoint (Problem.waypoints)
            k = int(np.argmin(np.abs(t_nodes - tw)))
            for dof, value in values.items():
                self._con(w[self.nodes[k].x][dof] - value, -tol, tol, "waypoint")
        if self.tie_nodes:  # a node's force needs the foot on the ground at its neighbour nodes too
            for k, b in enumerate(self.nodes):
                tie = self._node_tie(w, k, b)
                self.tie_rows += [(points, b) for points in self._node_tie_points(k)]
                slack = self.eps if self.mode == "relaxed" else w[self.node_tie_slacks[k]]
                self._con(tie - slack, -np.inf, 0.0, "complementarity")
        if p.variable_dt and p.fixed_duration:
            self._con(ca.sum1(ca.vertcat(*[w[i] for i in self.dt_index])) - p.duration, 0.0, 0.0, "duration")
        e_N = w[self.nodes[-1].x] - xg
        cost += ca.dot(ca.DM(p.H) * e_N, e_N)
        if self.mode == "penalty" and self.n_products:
            slacks = ([w[b.s] for b in self.nodes + self.mids] + [w[i] for i in self.tie_slacks]
                      + [w[i] for i in self.node_tie_slacks])
            cost += self.penalty_weight * ca.sum1(ca.vertcat(*slacks))
        self.cost = cost
        self.nlp = {"x": self.w, "f": cost, "g": ca.vertcat(*self._g), "p": ca.vertcat(self.eps, self.pc, self.x_goal)}
        self.lbx, self.ubx = np.concatenate(self._lbw), np.concatenate(self._ubw)
        self.lbg, self.ubg = np.concatenate(self._lbg), np.concatenate(self._ubg)
        self.g_kind = np.array(self._g_kind)

    def schedule_bounds(self, y: np.ndarray, g: np.ndarray, friction: bool = True):
        """Bounds that fix the contact schedule of a plan: the NLP without complementarity.

        Args:
            y: (n_w,) a plan's scaled NLP point of this transcription, g: its constraint values.
        Returns:
            (lbx, ubx, lbg, ubg, dropped): every complementarity pair held in the branch the plan
            is in (``ContactModel.fixed_schedule``: stance or flight per contact and point,
            sticking or sliding), the products that vanish by those bounds freed (``dropped``,
            a bool mask over g). What remains is a smooth NLP with the plan's contact sequence.
            A tie (a force here needs the foot on the ground at a neighbouring point) fixes the
            smaller of that gap and this force.
        """
        c = self.problem.contact
        lbx, ubx, lbg, ubg = self.lbx.copy(), self.ubx.copy(), self.lbg.copy(), self.ubg.copy()
        dropped = self.g_kind == "complementarity"
        ubg[dropped] = np.inf
        ineq_row, n_ineq = {}, self._point.size1_out(2)
        for b, i0, p0 in self.point_rows:
            ineq_row[b.x.start] = i0
            eq, zero, keep = c.fixed_schedule(g[i0: i0 + n_ineq], y[b.z], friction)
            for r in eq:
                lbg[i0 + r] = ubg[i0 + r] = 0.0
            for j in zero:
                lbx[b.z.start + j] = ubx[b.z.start + j] = 0.0
            for r in keep:
                ubg[p0 + r], dropped[p0 + r] = self.ubg[p0 + r], False
        for gap_points, fb in self.tie_rows:
            for i in range(self.problem.robot.nc):
                jn = fb.z.start + i * c.per_contact  # this point's normal force λ_n / W
                for gp in gap_points:
                    if ubx[jn] == 0.0:
                        break
                    row = ineq_row[gp.x.start] + c.gap_row(i)
                    if y[jn] < g[row]:
                        lbx[jn] = ubx[jn] = 0.0
                    else:
                        lbg[row] = ubg[row] = 0.0
        return lbx, ubx, lbg, ubg, dropped

    def _between_gaps(self, x0, x1, h, scheme):
        """The feet's gaps at the TERRAIN_SAMPLES fractions of an interval, on the scheme's
        interpolant of q (Hermite cubic of q and v for Hermite-Simpson, else linear)."""
        nv, contact = self.nv, self.problem.contact
        q0, v0, q1, v1 = x0[:nv], x0[nv:], x1[:nv], x1[nv:]
        out = []
        for s in TERRAIN_SAMPLES:
            if scheme.uses_midpoint:
                q = ((2 * s**3 - 3 * s**2 + 1) * q0 + (s**3 - 2 * s**2 + s) * h * v0
                     + (-2 * s**3 + 3 * s**2) * q1 + (s**3 - s**2) * h * v1)
            else:
                q = q0 + s * (q1 - q0)
            out.append(contact.gaps(q))
        return ca.vertcat(*out)

    # ------------------------------------------------------------------ guesses
    def node_times(self, wv: np.ndarray | None = None) -> np.ndarray:
        p = self.problem
        if p.variable_dt and wv is not None:
            dts = np.array([wv[i][0] for i in self.dt_index])
            return np.concatenate([[0.0], np.cumsum(dts)])
        return np.linspace(0.0, p.duration, p.nodes)

    def initial_guess(self, warm=None) -> np.ndarray:
        """y0: linear interpolation from start to goal, or a ``Trajectory`` resampled (warm start)."""
        p = self.problem
        w0 = np.zeros(self._size)
        t_nodes = self.node_times()
        t_mids = (t_nodes[:-1] + t_nodes[1:]) / 2
        r = p.robot

        def fill(b: _Block, t):
            if warm is not None:
                q, v, u = (arr[0] for arr in warm.sample(t))
                x = np.concatenate([q, v])
                a = _interp_rows(warm.t, warm.a, t)
                z = self._contact_guess_from(warm, t, q)
            else:
                x = p.guess_state(t)
                u = _neutral_controls(r, x[: r.nv])
                z = p.contact.guess(x[: r.nv])
                x = np.clip(x, p.x_lower, p.x_upper)
                # accelerations consistent with the guessed state: zero dynamics residual
                _, _, _, _, f_ext = self._point(x[: r.nv], x[r.nv:], np.zeros(r.nv), u, z, self.pc_value)
                a = np.asarray(r.forward_dynamics(x[: r.nv], x[r.nv:], u, f_ext)).ravel()
            sc = self.scale
            w0[b.x] = np.clip(x / sc[b.x], self.lbx[b.x], self.ubx[b.x])
            w0[b.a] = a / sc[b.a]
            w0[b.u] = np.clip(u / sc[b.u], self.lbx[b.u], self.ubx[b.u])
            w0[b.z] = np.clip(z / sc[b.z], self.lbx[b.z], self.ubx[b.z])

        for k, b in enumerate(self.nodes):
            fill(b, t_nodes[k])
        for k, b in enumerate(self.mids):
            fill(b, t_mids[k])
        for i in self.dt_index:
            w0[i] = p.h_nominal
        return w0

    def _contact_guess_from(self, warm, t, q):
        """The contact model's variables matching a warm-start trajectory's forces at t."""
        F = _interp_rows(warm.t, warm.contact_force.reshape(warm.N, -1), t).reshape(-1, 3)
        return self.problem.contact.variables_from_forces(F)

    # ------------------------------------------------------------------ solution
    def unpack(self, wv: np.ndarray) -> dict:
        """Arrays of the solution: t (N,), q, v, a (N, nv), u (N, nu), z (N, nz), forces
        (N, nc, 3), f_ext (N, nv), plus the midpoint controls u_mid (N-1, nu) and contact
        forces forces_mid (N-1, nc, 3) if the scheme has midpoints (else None)."""
        wv = np.asarray(wv, dtype=float).ravel() * self.scale  # physical values
        nv = self.nv
        out = {k: [] for k in ("q", "v", "a", "u", "z", "forces", "f_ext", "products")}
        for b in self.nodes:
            x = wv[b.x]
            _, F, _, prod, fext = self._point(x[:nv], x[nv:], wv[b.a], wv[b.u], wv[b.z], self.pc_value)
            out["q"].append(x[:nv])
            out["v"].append(x[nv:])
            out["a"].append(wv[b.a])
            out["u"].append(wv[b.u])
            out["z"].append(wv[b.z])
            out["forces"].append(np.asarray(F).reshape(-1, 3))
            out["f_ext"].append(np.asarray(fext).ravel())
            out["products"].append(np.asarray(prod).ravel())
        if self.tie_nodes:
            out["products"] = [np.concatenate([p, np.asarray(self._node_tie(wv, k, b)).ravel()])
                               for k, (p, b) in enumerate(zip(out["products"], self.nodes))]
        result = {k: np.array(v) for k, v in out.items()}
        result["forces"] = result["forces"].reshape(len(self.nodes), self.problem.robot.nc, 3)
        result["u_mid"] = np.array([wv[b.u] for b in self.mids]) if self.mids else None
        mid_out = [self._point(wv[b.x][:nv], wv[b.x][nv:], wv[b.a], wv[b.u], wv[b.z], self.pc_value)
                   for b in self.mids]
        mids_prod = [np.asarray(o[3]).ravel() for o in mid_out]
        if self._tie is not None:  # the midpoint force against the gaps at the interval's nodes
            mids_prod = [np.concatenate([p, np.asarray(self._tie(wv[b0.x][:nv], wv[b1.x][:nv], wv[m.z])).ravel()])
                         for p, b0, b1, m in zip(mids_prod, self.nodes[:-1], self.nodes[1:], self.mids)]
        result["products_mid"] = np.array(mids_prod) if mids_prod else np.zeros((0, self.n_products + self.n_tie))
        result["forces_mid"] = (np.array([np.asarray(o[1]).reshape(-1, 3) for o in mid_out])
                                .reshape(len(self.mids), self.problem.robot.nc, 3) if self.mids else None)
        result["t"] = self.node_times(wv)
        return result


def _interp_rows(t_src, rows, t):
    rows = np.asarray(rows, dtype=float)
    return np.array([np.interp(t, t_src, rows[:, j]) for j in range(rows.shape[1])])


def _neutral_controls(robot, q) -> np.ndarray:
    """Controls that exert no actuator force at q: 0 for motors, the joint position for
    position (series-spring) actuators."""
    m = robot.mj
    u = np.zeros(robot.nu)
    for a in range(robot.nu):
        if m.actuator_biasprm[a, 1] != 0 and m.actuator_gainprm[a, 0] != 0:
            d = m.jnt_dofadr[m.actuator_trnid[a, 0]]
            u[a] = -m.actuator_biasprm[a, 1] * q[d] / m.actuator_gainprm[a, 0]
    return u
