"""The one iLQR solver (Li & Todorov 2004) of the trackers: backward pass, line search and the
Levenberg–Marquardt schedule, with every constant in :class:`ILQRSettings`.

Problem (:class:`ILQRProblem`): from x_0, minimise the tracking cost of
:mod:`validate.controllers.tracking`, ``J = Σ ½ e_xᵀ Q_k e_x + ½ e_uᵀ R e_u + ½ e_Tᵀ Q_f e_T``, over
the controls of a simulator, inside the actuators' box [lo, hi]. The simulator is a *dynamics*
object (:mod:`validate.controllers.dynamics`) with

    rollout(x0, Xn, Un, d, G, alpha) -> (X (T+1, nx), U (T, nu)) or (None, None)
        the closed-loop run of u_k = Un_k + α d_k + G_k (x_k − Xn_k) (clipped) — None when the
        simulation broke (NaN, MuJoCo warning);
    linearize(X, U) -> (A (T, nx, nx), B (T, nx, nu))  along the nominal.

Iteration: linearise along the nominal (Gauss–Newton: no second derivatives of the dynamics);
:func:`backward_pass` with μ added to Q_uu and the control box handled by removing clamped
controls from the step's QP (box-DDP's active set on the nominal); try α in ``alphas`` (the
true simulated cost decides: ``J_new < J`` and, with ``armijo`` set, at least ``armijo`` × the
predicted decrease); none accepted → μ × ``mu_increase`` and again, until μ > ``mu_max`` (then
the solve stops, ``no_decrease``, μ back to ``mu_min``); accepted → μ ÷ ``mu_decrease`` (not below
``mu_min``). The solve stops after ``iterations``, when the relative decrease is below ``tol``
(``converged``), or at the wall-clock ``deadline`` (``budget``: anytime, the best run so far).

Two callers, two settings instances, the constants each had before they shared this code:
:data:`REFINE_SETTINGS` (the ``ilqr`` refinement: μ ≤ 1e10, Armijo 1e-4, tol 1e-4) and
:data:`MPC_LEGACY_SETTINGS` (the original ``mpc``: μ ≤ 1e8, plain decrease, no tol), and the new
MPC's :data:`MPC_SETTINGS`.

The backward pass runs in C (:mod:`.native`: compiled once per machine by gcc, loaded with
ctypes) unless ``ILQRSettings.native`` is off or no compiler is found; :func:`backward_pass` is
the NumPy reference, and the test suite holds the two equal to 1e-12. The legacy MPC keeps the
NumPy pass, so that it still times the original algorithm.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.linalg import _umath_linalg

from validate.controllers.native import backward_pass_c, library
from validate.controllers.tracking import quadratic_cost

# The kernels behind np.linalg.cholesky / np.linalg.solve, called directly: the same LAPACK
# routines and so the same numbers, without the wrappers' per-call checks (a third of the
# backward pass's time on 2×2–4×4 systems). A failed factorisation comes back as NaN.


def _cholesky(a):
    return _umath_linalg.cholesky_lo(a, signature="d->d")


def _solve(a, b):
    return _umath_linalg.solve(a, b, signature="dd->d")

ALPHAS = tuple(2.0 ** -i for i in range(7))


@dataclass(frozen=True)
class ILQRSettings:
    """Every constant of the solve (see the module docstring)."""

    mu_init: float = 1e-6
    mu_min: float = 1e-6
    mu_max: float = 1e10
    mu_increase: float = 10.0
    mu_decrease: float = 3.0
    alphas: tuple = ALPHAS
    armijo: float | None = 1e-4
    #: let the dynamics abandon a line-search rollout once its stage cost exceeds the nominal's
    abandon: bool = False
    tol: float | None = 1e-4
    #: μ increases within one iteration before it gives up (None: until ``mu_max``)
    retries: int | None = None
    #: the backward pass in C (:mod:`.native`, the same arithmetic to rounding, 6–16× faster
    #: on these sizes) when a C compiler is available; False: the NumPy reference below
    native: bool = True


#: the ``ilqr`` controller's offline refinement
REFINE_SETTINGS = ILQRSettings()
#: the receding-horizon solves of the original ``mpc`` (preset ``legacy``)
MPC_LEGACY_SETTINGS = ILQRSettings(mu_max=1e8, armijo=None, tol=None, native=False)
#: the receding-horizon solves of the new ``mpc`` (preset ``default``): a short line search and
#: an early give-up — the next re-plan comes 10 ms later, from a better warm start; candidates
#: that cannot win are abandoned mid-rollout (``abandon``; the same decisions)
MPC_SETTINGS = ILQRSettings(mu_max=1e8, alphas=(1.0, 0.5, 0.25), armijo=None, tol=None, retries=1, abandon=True)


@dataclass
class ILQRProblem:
    """Reference Xr (≥ T, nx), Ur (T, nu); weights Q_k (T, nx, nx), R, terminal Q_f and target
    x̄_T; control box lo, hi (nu,)."""

    Xr: np.ndarray
    Ur: np.ndarray
    Qk: np.ndarray
    R: np.ndarray
    Qf: np.ndarray
    xT: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def cost(self, X, U) -> float:
        return quadratic_cost(X, U, self.Xr, self.Ur, self.Qk, self.R, self.Qf, self.xT)


@dataclass
class ILQRResult:
    X: np.ndarray
    U: np.ndarray
    G: np.ndarray
    J: float
    mu: float
    iterations: int
    reason: str
    history: list = field(default_factory=list)
    #: line-search rollouts and linearisations done
    rollouts: int = 0
    linearizations: int = 0
    backward_passes: int = 0


def backward_pass(A, B, X, U, Xr, Ur, Qk, R, Qf, xT, mu, lo, hi):
    """One iLQR backward pass; (d (T, nu), G (T, nu, nx), expected (linear, quadratic) decrease)
    or None when Q_uu is not positive definite."""
    with np.errstate(invalid="ignore", over="ignore", divide="ignore", under="ignore"):
        return _backward_pass(A, B, X, U, Xr, Ur, Qk, R, Qf, xT, mu, lo, hi)


def _backward_pass(A, B, X, U, Xr, Ur, Qk, R, Qf, xT, mu, lo, hi):
    T, nu = U.shape
    nx = X.shape[1]
    d = np.zeros((T, nu))
    G = np.zeros((T, nu, nx))
    Vx = Qf @ (X[T] - xT)
    Vxx = Qf.copy()
    lin_dec = quad_dec = 0.0
    eye = np.eye(nu)
    # controls at a bound of the box (the active-set test below needs only these steps)
    at_hi, at_lo = U >= hi - 1e-9, U <= lo + 1e-9
    bounded = (at_hi | at_lo).any(axis=1).tolist()
    full_rhs = np.empty((nu, nx + 1))
    for k in range(T - 1, -1, -1):
        Ak, Bk = A[k], B[k]
        Qx = Qk[k] @ (X[k] - Xr[k]) + Ak.T @ Vx
        Qu = R @ (U[k] - Ur[k]) + Bk.T @ Vx
        VB = Vxx @ Bk
        Qxx = Qk[k] + Ak.T @ Vxx @ Ak
        Quu = R + Bk.T @ VB
        Qux = VB.T @ Ak
        Quu_r = Quu + mu * eye
        # box-DDP's active set on the nominal: a control at its bound that the step would
        # push further out is held there (no feed-forward, no feedback)
        if not bounded[k]:  # nothing clamped: the whole QP (same arithmetic, fewer calls)
            L = _cholesky(Quu_r)
            if L[0, 0] != L[0, 0]:  # NaN: not positive definite
                return None
            full_rhs[:, 0] = Qu
            full_rhs[:, 1:] = Qux
            sol = -_solve(L.T, _solve(L, full_rhs))
            d[k] = sol[:, 0]
            G[k] = sol[:, 1:]
        else:
            step = -Qu
            clamped = (at_hi[k] & (step > 0)) | (at_lo[k] & (step < 0))
            free = ~clamped
            if np.any(free):
                H = Quu_r[np.ix_(free, free)]
                L = _cholesky(H)
                if L[0, 0] != L[0, 0]:
                    return None
                rhs = np.column_stack((Qu[free], Qux[free]))
                sol = -_solve(L.T, _solve(L, rhs))
                d[k, free] = sol[:, 0]
                G[k][free] = sol[:, 1:]
        dk, Gk = d[k], G[k]
        lin_dec += float(dk @ Qu)
        quad_dec += float(0.5 * dk @ Quu @ dk)
        Vx = Qx + Gk.T @ Quu @ dk + Gk.T @ Qu + Qux.T @ dk
        Vxx = Qxx + Gk.T @ Quu @ Gk + Gk.T @ Qux + Qux.T @ Gk
        Vxx = 0.5 * (Vxx + Vxx.T)
    return d, G, (lin_dec, quad_dec)


def solve(dynamics, problem: ILQRProblem, x0, X, U, J: float, G, iterations: int,
          settings: ILQRSettings = REFINE_SETTINGS, mu: float | None = None,
          deadline: float | None = None, log=None) -> ILQRResult:
    """Improve the nominal run (X, U) of cost J (its gains G) by up to ``iterations`` iLQR
    iterations; ``mu``: the regularisation to start from (default ``settings.mu_init``);
    ``deadline``: a ``time.perf_counter()`` value after which no new iteration starts and the
    line search stops. Returns the best run found (the nominal itself when nothing was accepted)."""
    s = settings
    mu = s.mu_init if mu is None else mu
    backward = backward_pass_c if s.native and library() is not None else backward_pass
    it, reason, history = 0, "iterations", [J]
    nroll = nlin = nback = 0
    for it in range(1, iterations + 1):
        if deadline is not None and time.perf_counter() >= deadline:
            it, reason = it - 1, "budget"
            break
        A, B = dynamics.linearize(X, U)
        nlin += 1
        accepted = out_of_time = False
        tries = 0
        while mu <= s.mu_max and (s.retries is None or tries <= s.retries):
            tries += 1
            back = backward(A, B, X, U, problem.Xr, problem.Ur, problem.Qk, problem.R, problem.Qf,
                                 problem.xT, mu, problem.lo, problem.hi)
            nback += 1
            if back is None:
                mu *= s.mu_increase
                continue
            d, Gn, (l1, l2) = back
            for alpha in s.alphas:
                # a candidate whose stage cost alone reaches J cannot be accepted: the dynamics
                # may abandon it early (DirectDynamics.rollout)
                Xn, Un = dynamics.rollout(x0, X, U, d, Gn, alpha, stop_above=(problem, J) if s.abandon else None)
                nroll += 1
                Jn = np.inf if Xn is None else problem.cost(Xn, Un)
                expected = -(alpha * l1 + alpha**2 * l2)
                if Jn < J and (s.armijo is None or expected <= 0 or (J - Jn) >= s.armijo * expected):
                    accepted = True
                    break
                if deadline is not None and time.perf_counter() >= deadline:
                    out_of_time = True
                    break
            if accepted or out_of_time:
                break
            mu *= s.mu_increase
        if not accepted:
            reason = "budget" if out_of_time else "no_decrease"
            if not out_of_time:
                mu = s.mu_min
            break
        rel = (J - Jn) / max(abs(J), 1e-12)
        X, U, J, G = Xn, Un, Jn, Gn
        mu = max(mu / s.mu_decrease, s.mu_min)
        history.append(J)
        if log is not None:
            log(f"  ilqr it {it:3d}  J {J:.6g}  alpha {alpha:.3g}  mu {mu:.1e}")
        if s.tol is not None and rel < s.tol:
            reason = "converged"
            break
    return ILQRResult(X=X, U=U, G=G, J=J, mu=mu, iterations=it, reason=reason, history=history,
                      rollouts=nroll, linearizations=nlin, backward_passes=nback)
