"""Solve a transcribed problem with IPOPT, CasADi's SQP method or fatrop, and return a plan.

A failed solve is a failure everywhere: ``SolveResult.success`` is False, the status is
the solver's own, and the command line writes no plan file and exits non-zero. Success means
two things: the solver converged **and** the plan's final base position is within the task's
goal tolerance (``Problem.meta["goal_tolerance_m"]``); ``failure`` says which did not hold.

Hard contacts are solved by homotopy on the complementarity relaxation ε (each stage
warm-started from the previous one, primal and dual), ending at ``eps_final``.
"""
from __future__ import annotations

import collections
import contextlib
import dataclasses
import hashlib
import signal
import threading
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from assets.provenance import environment
from trajopt.blas import pin_blas_threads
from trajopt.heap import keep_heap_memory
from trajopt.contact import get_contact_model
from trajopt.problem import Problem
from trajopt.schemes import get_scheme
from trajopt.trajectory import Trajectory, TrajectoryError
from trajopt.transcription import Transcription, check_max_penetration

SOLVERS = ("ipopt", "sqp", "fatrop")
#: fatrop is refused with a reason: measured with CasADi 3.8.2, its structure detection
#: ('auto', with the 'equality' option) rejects our stage layout ("specified structure of A does
#: not correspond to what the interface can handle")
#: complementarity relaxation schedule (scaled units, see trajopt.contact.base): the stages
#: before ``eps_final`` (1e-6). Measured from the soft plan (2026-12-18, HS, wall s, iterations),
#: 1e-2 → 1e-4 → 1e-6 against 1e-4 → 1e-6: planar noslip 3.5 (285) / 2.1 (173), planar
#: Coulomb 8.5 (572) / 6.6 (472), biped noslip 58 (1300) / 45 (923), biped Coulomb 61 (873) /
#: 27 (747), 3D noslip 304 (2081, cost 27.8) / 136 (1340, cost 15.1). The shorter schedules
#: land in other local optima, and on the planar hop those fail the audit's flight-momentum
#: check (unexplained Δv in the first flight, m/s, noslip / Coulomb): 1e-4 → 1e-6 0.014 / 0.010,
#: 1e-3 → 1e-6 0.0008 / 0.015, straight to 1e-6 0.017 / 0.021 (and Coulomb 32 s), against
#: 0.003 / 0.0009 with three stages — so the three stages stay the default.
EPS_SCHEDULE = (1e-2, 1e-4)
#: soft contact: stiffness continuation (``solve(stiffness_schedule=STIFFNESS_SCHEDULE)``,
#: ``solve --stiffen``; off by default), stages of (f0, κ) as multiples of the MJCF's constants
#: (``soft_contact``: f0 = 50 N, κ = 1e4 N/m, chosen so that IPOPT converges from the guess),
#: each warm-started from the previous one, primal and dual; the last is the plan's model (meta
#: ``soft_contact_params``): f0 = 5 N, κ = 3.16e5 N/m, a force decaying over f0/κ = 16 µm
#: instead of 5 mm. Measured with midpoint_rate=True (HS, default N, audit on the interpolant;
#: load average 6-9; with the default rate term the planar hop's penetration went 2.9 → 3.7 cm):
#: deepest penetration planar 3.3 → 2.2 cm, biped 7.3 → 2.2 cm, 3D hopper 10.3 → 0.96 cm; the
#: force on a foot > 5 mm up vanishes (406 / 37 / 35 N → 0), but the stiff ground is then hit at
#: single collocation points between nodes (flight Δv_com 0.2-2 m/s), like hard contact without
#: ties; CPU 3.3 → 7.6 s, 4.3 → 38 s, 28 → 63 s. One-interval base defect under ``mujoco``
#: 2.0 → 2.3, 9.0 → 15.9, 15.1 → 8.0 mm; open-loop divergence 0.47 → 0.51, 0.35 → 0.28,
#: 0.88 → 0.63 s: no consistent gain, hence not the default. Steps ×√10 in κ converge in
#: 26-100 iterations each; ×10 steps took 638, and κ = 1e6 N/m did not converge in 3000.
STIFFNESS_SCHEDULE = ((1.0, 1.0), (0.5, 3.16), (0.2, 10.0), (0.1, 31.6))
#: iteration cap of a depth-bounded first stiffness stage before it is re-solved unbounded
#: (``solve(max_penetration=..., stiffness_schedule=...)``)
DEPTH_PROBE_ITER = 1000
#: IPOPT restarted at a previous primal-dual solution (homotopy stages after the first)
WARM_START_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
                      "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.mu_init": 1e-5}

#: ``solve(contact_schedule=...)``: what of a warm plan's contact schedule a restart holds
CONTACT_SCHEDULES = ("free", "stance", "full")
#: a plan solved on a fixed contact schedule is kept if it meets every bound of the full NLP
#: within this (scaled units; IPOPT's own bound relaxation leaves ~1e-8)
SCHEDULE_TOLERANCE = 1e-7
#: iteration cap of the try on a held contact schedule before the full restart takes over (held
#: solves that converged took 29-150 iterations on the default and random tasks; a schedule the
#: task cannot keep ran 600 before IPOPT gave up, measured on the planar hop's random tasks)
SCHEDULE_MAX_ITER = 200


@dataclass
class SolveResult:
    """Outcome of one solve. ``trajectory`` is None when no solution was produced."""

    success: bool
    status: str
    iterations: int
    solve_time_s: float
    solve_cpu_s: float
    cost: float
    max_defect: float
    max_dynamics_residual: float
    max_complementarity: float
    goal_error_m: float
    trajectory: Trajectory | None
    stages: list = field(default_factory=list)
    converged: bool = False
    failure: str | None = None

    def summary(self) -> dict:
        return {k: getattr(self, k) for k in ("success", "converged", "failure", "status", "iterations", "solve_time_s", "solve_cpu_s", "cost",
                                               "goal_error_m", "max_defect", "max_dynamics_residual",
                                               "max_complementarity")}


@contextlib.contextmanager
def _interrupts_reraised():
    """CasADi turns a Ctrl-C inside IPOPT into the status ``NonIpopt_Exception_Thrown`` and
    returns normally; this notes the SIGINT (then lets CasADi abort the solve as before) and
    raises KeyboardInterrupt once the solver has returned, so that no interrupted solve can be
    reported as a failed or successful one. It yields the list of SIGINTs seen, for the caller
    to check between steps. ``solve`` holds it over the whole build and every stage: a process
    that starts with SIGINT ignored (a background job: CI, ``nohup``) has no Python handler
    outside it, and a Ctrl-C while the solvers were built (3 s and more for the 3D hop) was
    lost — the plan was solved and written."""
    seen: list = []
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return
    previous = signal.getsignal(signal.SIGINT)

    def note(signum, frame):
        seen.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, note)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)
    if seen:
        raise KeyboardInterrupt


def _solver_options(solver: str, verbose: bool, max_iter: int, max_wall_time: float | None = None) -> dict:
    if solver == "ipopt":
        extra = {"ipopt.max_wall_time": float(max_wall_time)} if max_wall_time else {}
        return {**extra,
            "expand": True,
            "print_time": False,
            "ipopt.print_level": 5 if verbose else 0,
            "ipopt.print_frequency_iter": 10,
            "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter,
            "ipopt.tol": 1e-8,
            "ipopt.constr_viol_tol": 1e-8,
            "ipopt.acceptable_tol": 1e-6,
            "ipopt.acceptable_constr_viol_tol": 1e-7,
            "ipopt.acceptable_iter": 10,
            "ipopt.mu_strategy": "monotone",  # measured: fewer iterations than adaptive here
            "ipopt.mu_init": 1e-2,
            "ipopt.linear_solver": "mumps",
        }
    if solver == "sqp":
        return {
            "expand": True,
            "print_time": False,
            "print_header": verbose,
            "print_iteration": verbose,
            "print_status": False,
            "max_iter": max_iter,
            "qpsol": "qrqp",
            "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
            "tol_pr": 1e-8,
            "tol_du": 1e-6,
            "error_on_fail": False,
        }
    raise ValueError(f"unknown solver {solver!r}; allowed: {', '.join(SOLVERS)}")


def _derivatives_of(nlp_solver) -> dict:
    """The IPOPT solver's own derivative functions (objective gradient, constraint Jacobian,
    Lagrangian Hessian), as options for another IPOPT solver of the same NLP: CasADi then skips
    generating them again, which is most of a solver's build (``benchmarks.planner_ideas build``,
    HS soft, median of 3: planar hop 0.86 → 0.27 s, biped 2.04 → 0.85 s, 3D hop 5.71 → 1.61 s).
    The functions are the same objects, so both solvers take bit-for-bit the same steps."""
    return {"grad_f": nlp_solver.get_function("nlp_grad_f"), "jac_g": nlp_solver.get_function("nlp_jac_g"),
            "hess_lag": nlp_solver.get_function("nlp_hess_l")}


class SolverCache:
    """The IPOPT solvers built in this process, by the NLP they solve and their options.

    CasADi's ``nlpsol`` generates the NLP's gradient, Jacobian and Lagrangian Hessian when it
    is built: 1.4 / 2.5 / 9.5 s for the planar hop, the biped and the 3D hop (HS soft, default
    N, measured 2026-12-18 on an AMD EPYC core; the transcription itself takes 0.3-0.5 s). A
    batch of tasks of one structure, their goal an NLP parameter
    (``Transcription(goal_parameter=True)``), pays that once. The key is a hash of the
    serialised (x, p) ↦ (f, g) function, so two NLPs share a solver only if their expression
    graphs are the same, whatever made them so. Least recently used entries are dropped beyond
    ``capacity`` (a 3D hop's three solvers hold some hundred MB)."""

    def __init__(self, capacity: int = 3):
        self.capacity = capacity
        self._entries: collections.OrderedDict[str, dict] = collections.OrderedDict()
        self.hits = self.misses = 0

    @staticmethod
    def key(nlp: dict, plugin: str, opts: dict) -> str:
        graph = ca.Function("nlp_key", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize()
        return hashlib.sha256((graph + plugin + repr(sorted(opts.items()))).encode()).hexdigest()

    def solvers(self, key: str) -> dict:
        """The dict of named solvers for ``key`` (empty on first use: fill it)."""
        if key in self._entries:
            self.hits += 1
            self._entries.move_to_end(key)
        else:
            self.misses += 1
            self._entries[key] = {}
            while len(self._entries) > self.capacity:
                self._entries.popitem(last=False)
        return self._entries[key]

    def clear(self) -> None:
        self._entries.clear()
        self.hits = self.misses = 0


#: the process's solver cache, used by ``solve(shared_build=True)``
SOLVER_CACHE = SolverCache()


def solve(problem: Problem, scheme: str = "hermite_simpson", solver: str = "ipopt",
          warm_start: Trajectory | None = None, verbose: bool = False,
          complementarity: str = "relaxed", eps_final: float = 1e-6, max_iter: int = 3000,
          max_wall_time: float | None = None, symbolic: str = "SX",
          contact_ties: str = "stance", midpoint_rate: bool = False,
          stiffness_schedule=None, soft_start: bool = True, eps_schedule=None,
          max_penetration: float | None = None, shared_build: bool = False,
          warm_duals: bool = False, restart_options: dict | None = None,
          contact_schedule: str = "free") -> SolveResult:
    """Transcribe ``problem`` with ``scheme`` and solve it.

    Args:
        warm_start: a Trajectory to start from (resampled onto this problem's nodes).
        complementarity: ``relaxed`` (ε homotopy) or ``penalty`` (elastic mode).
        eps_final: last ε of the homotopy (hard contacts), scaled units (m, m/s).
        eps_schedule: the ε stages before ``eps_final`` (default ``EPS_SCHEDULE``).
        max_wall_time: IPOPT's wall-clock limit per stage, s (a stopped solve is a failure).
        symbolic: ``SX`` (default) or ``MX`` without expansion (the textbook baseline that
            ``benchmarks/bench_planner.py mx`` compares against).
        contact_ties: ``stance`` (default), ``midpoints`` or ``free``: where a hard contact force
            may act (``trajopt.transcription.CONTACT_TIE_MODES``).
        midpoint_rate: charge the control-rate term over half intervals through the midpoint
            control; False (default) keeps the node-only rate term (see Transcription._rate_cost).
        stiffness_schedule: soft contact only — stages of (f0, κ) multipliers of the MJCF's
            constants (``STIFFNESS_SCHEDULE``); ``((1, 1),)`` solves the MJCF's model alone.
        max_penetration: soft contact only — the feet sink at most this deep (m) at every node,
            midpoint and ``TERRAIN_SAMPLES`` fraction of every interval (a constraint; the
            report's model, unbounded, is the default). With a ``stiffness_schedule`` it tightens
            stage by stage, 2^(n−1−k)·D at stage k of n; a first stage that cannot meet its
            bound within ``DEPTH_PROBE_ITER`` iterations is re-solved unbounded.
        soft_start: hard contacts without ``warm_start`` — first solve the same problem with the
            soft contact model and start the ε homotopy from that plan; its
            iterations and time count in the result (stage ``contact: soft``).
        warm_duals: with a ``warm_start`` plan that carries the NLP solution of a transcription of
            this one's shape (``Trajectory.nlp_x`` …: the same scheme and contact model, the same
            numbers of variables and constraints), restart IPOPT from that primal-dual point (``WARM_START_OPTIONS``)
            instead of the resampled plan alone (``trajopt.library``); a hard plan solved to
            ``eps_final`` or below then resumes at ``eps_final`` (no homotopy, unless
            ``eps_schedule`` is given).
        restart_options: IPOPT options over ``WARM_START_OPTIONS`` for the solver that restarts
            from a primal-dual point (later homotopy stages, ``warm_duals``), e.g.
            ``{"ipopt.mu_strategy": "adaptive"}`` (``benchmarks/library_starts.py --options``).
            A solver of its own, cached under these options.
        contact_schedule: hard contacts with a primal-dual start (``warm_duals``): ``free``
            (default) restarts the full NLP; ``stance`` first solves it with the warm plan's
            stance and flight held by bounds at every point (``Transcription.schedule_bounds``:
            Φ = 0 or λ_n = 0; Coulomb's sticking and sliding stay complementarity), ``full``
            holds sticking and sliding too (a smooth NLP without complementarity). If that
            converges within ``SCHEDULE_MAX_ITER`` iterations to a point of the full NLP (every
            bound within ``SCHEDULE_TOLERANCE``) it is the plan, a local optimum for the warm plan's contact sequence (stage ``schedule``);
            otherwise the full NLP is restarted from the warm point, its iterations added.
        shared_build: transcribe with the goal as an NLP parameter and take the IPOPT solvers
            from ``SOLVER_CACHE``, building them on first use: a batch of tasks that differ in
            goal and start (``trajopt.library``, ``bench_planner library``) builds once. The
            plan of one task differs from the default build's in rounding only, which can be
            enough to reach another local optimum (Transcription's ``goal_parameter``).

    A problem with ``end_at_rest`` and no ``warm_start`` is solved by a rest continuation: the
    stages above with the last node's accelerations free (stages ``end: free``), then one more
    stage at the last ε and stiffness with a_N = 0 (a static equilibrium), warm from the previous
    stage's primal-dual point. Measured (HS, soft, landed code): +8 iterations on the planar hop,
    +22 biped, +16 3D hop, +17 ``hop_around``; a cold IPOPT restart from the free plan's primal
    point alone took +33 / +37 / +100 / +448 (``hop_around`` 66 s instead of 32 s of CPU).
    """
    pin_blas_threads()  # the same plan in every process (trajopt.blas)
    keep_heap_memory()  # MUMPS's workspace stays mapped between factorisations (trajopt.heap)
    sch = get_scheme(scheme)
    if solver not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; allowed: {', '.join(SOLVERS)}")
    if solver == "fatrop":
        raise ValueError("fatrop does not apply here: its structure detection needs x_{k+1} = F(x_k, u_k) "
                         "stages, and this transcription (accelerations and midpoints as variables, implicit "
                         "dynamics) has none; use --solver ipopt or sqp")
    if contact_schedule not in CONTACT_SCHEDULES:
        raise ValueError(f"unknown contact schedule {contact_schedule!r}; allowed: {', '.join(CONTACT_SCHEDULES)}")
    check_max_penetration(problem.contact.name, max_penetration)  # before the soft start's work
    pre = None
    # rest continuation: the plan with a free end first, then its last node made a static
    # equilibrium by one more warm stage of the same NLP (only the bounds of a_N change; IPOPT
    # restarts from the free plan's primal-dual point). Solved with the constraint from the
    # start, the planar hop landed in another optimum (cost 6.56 instead of 5.71) that MPC could
    # not track in MuJoCo (falls in 4-5 of 6 variants), and hard plans started from that soft plan
    # drifted 4-6 mm in their first flight instead of 0.5 mm (measured; docs/results).
    rest_stage = bool(problem.end_at_rest and warm_start is None and problem.robot.nc)
    if soft_start and warm_start is None and problem.contact.hard and problem.robot.nc:
        soft = dataclasses.replace(problem, contact=get_contact_model("soft", problem.robot), end_at_rest=False)
        pre = solve(soft, scheme=scheme, solver=solver, verbose=verbose, max_iter=max_iter,
                    max_wall_time=max_wall_time, symbolic=symbolic, midpoint_rate=midpoint_rate,
                    shared_build=shared_build)
        if verbose:
            print(f"  soft start: {pre.status} after {pre.iterations} iterations", flush=True)
        if pre.converged and pre.trajectory is not None:
            warm_start = pre.trajectory
    with _interrupts_reraised() as interrupted:  # the build, every stage and the rest stage
        t_build = time.perf_counter()
        tr = Transcription(problem, sch, complementarity=complementarity, symbolic=symbolic,
                           contact_ties=contact_ties, midpoint_rate=midpoint_rate,
                           contact_parameters=bool(stiffness_schedule) and problem.contact.name == "soft",
                           max_penetration=max_penetration, goal_parameter=shared_build)
        opts = _solver_options(solver, verbose, max_iter, max_wall_time)
        if symbolic == "MX":
            opts["expand"] = False
        plugin = {"ipopt": "ipopt", "sqp": "sqpmethod"}[solver]
        built = SOLVER_CACHE.solvers(SolverCache.key(tr.nlp, plugin, opts)) if shared_build else {}

        def build(name, options):  # one nlpsol per name, from the cache if shared_build
            if name not in built:
                built[name] = ca.nlpsol(name, plugin, tr.nlp, options)
            return built[name]

        reused = "nlp" in built
        nlp_solver = build("nlp", opts)

        w0 = tr.initial_guess(warm_start)
        lam_x = lam_g = None
        dual_start = bool(warm_duals and solver == "ipopt" and warm_start is not None and warm_start.nlp_x is not None
                          and (warm_start.meta.get("scheme"), warm_start.meta.get("contact")) == (sch.name, problem.contact.name)
                          and warm_start.nlp_x.shape == w0.shape and warm_start.nlp_lam_g.shape == tr.lbg.shape)
        if dual_start:  # the warm plan's own NLP point (scaled y) and its multipliers
            w0, lam_x, lam_g = warm_start.nlp_x, warm_start.nlp_lam_x, warm_start.nlp_lam_g
        needs_homotopy = tr.n_products > 0 and complementarity == "relaxed"
        before = EPS_SCHEDULE if eps_schedule is None else eps_schedule
        source_eps = warm_start.meta.get("eps_final") if dual_start else None
        if dual_start and eps_schedule is None and source_eps is not None and source_eps <= eps_final:
            before = ()  # the warm point already satisfies the last ε: resume there
        eps_list = [e for e in before if e > eps_final] + [eps_final] if needs_homotopy else [0.0]
        pc0 = tr.contact_parameters_default()
        if pc0.size and stiffness_schedule:  # (ε, contact parameters) per stage
            schedule = [(eps_list[-1], pc0 * np.asarray(m, dtype=float)) for m in stiffness_schedule]
        else:
            schedule = [(e, pc0) for e in eps_list]
        n_free = len(schedule)  # the homotopy's stages; the rest stage (if any) repeats the last
        # bounds per stage: the homotopy with a free end (a_N unbounded), then the transcription's own
        lbx_free, ubx_free = tr.free_end_bounds() if rest_stage else (tr.lbx, tr.ubx)
        if rest_stage:
            schedule.append(schedule[-1])
        warm_solver = None
        shared = _derivatives_of(nlp_solver) if solver == "ipopt" else {}
        if solver == "ipopt" and (len(schedule) > 1 or dual_start):  # later stages restart IPOPT from the previous primal-dual point
            restart = dict(sorted((restart_options or {}).items()))
            name = "nlp_warm" + (f"_{hashlib.sha256(repr(restart).encode()).hexdigest()[:12]}" if restart else "")
            warm_solver = build(name, {**opts, **WARM_START_OPTIONS, **restart, **shared})
        held_solver = None
        if contact_schedule != "free" and dual_start and needs_homotopy:  # dual_start: warm_solver is built
            cap = min(max_iter, SCHEDULE_MAX_ITER)
            held_solver = build(f"{name}_held{cap}", {**opts, **WARM_START_OPTIONS, **restart, **shared,
                                                      "ipopt.max_iter": cap})
        build_s = time.perf_counter() - t_build
        stages, iterations, t0, cpu0 = [], 0, time.perf_counter(), time.process_time()
        sol, stats = None, {}
        schedule_used = "free" if dual_start and needs_homotopy else None
        if held_solver is not None:
            fixed, it, status = _solve_fixed_schedule(tr, nlp_solver, held_solver, w0, lam_x, lam_g,
                                                      tr.parameter_values(eps_final, pc0),
                                                      friction=contact_schedule == "full")
            iterations += it
            stages.append({"schedule": contact_schedule, "eps": eps_final, "status": status, "iterations": it,
                           "success": fixed is not None})
            if fixed is not None:
                sol, schedule_used = fixed, contact_schedule  # the plan; no restart of the full NLP
        depth_rows = tr.g_kind == "penetration"
        staged_depth = bool(depth_rows.any()) and n_free > 1
        # the bounded first stage, tried with an iteration cap (the planar hop and the biped
        # converge in 215-265 iterations; the 3D hopper's infeasible try ran 2623 before IPOPT said so)
        probe_solver = (build("nlp_depth", {**opts, **shared, "ipopt.max_iter": min(max_iter, DEPTH_PROBE_ITER)})
                        if staged_depth and solver == "ipopt" else nlp_solver)
        for stage, (eps, pc) in enumerate(schedule if sol is None else ()):
            if interrupted:  # a Ctrl-C while the solvers were built
                break
            # a depth bound under a stiffness schedule tightens with the stiffness: 2^(n-1-k)·D at
            # stage k of n (one jump from the unbounded depth to D at the last, stiffest stage
            # is infeasible for the biped); where the first, softest stage cannot stop a landing
            # within 2^(n-1)·D (the 3D hopper at κ = 1e4 N/m: infeasible) it is solved unbounded
            depth_factors = [2.0 ** max(n_free - 1 - stage, 0)] if staged_depth else [1.0]
            if staged_depth and stage == 0:
                depth_factors.append(np.inf)
            for factor in depth_factors:
                lbg = tr.lbg if factor == 1.0 else np.where(depth_rows, -np.inf if np.isinf(factor) else tr.lbg * factor, tr.lbg)
                free_end = rest_stage and stage < n_free
                args = dict(x0=w0, lbx=lbx_free if free_end else tr.lbx, ubx=ubx_free if free_end else tr.ubx,
                            lbg=lbg, ubg=tr.ubg, p=tr.parameter_values(eps, pc))
                current = probe_solver if stage == 0 and not np.isinf(factor) else nlp_solver
                if (stage > 0 or dual_start) and warm_solver is not None:
                    args.update(lam_x0=lam_x, lam_g0=lam_g)
                    current = warm_solver
                sol = current(**args)
                if interrupted:  # raised as KeyboardInterrupt when the with block ends
                    break
                stats = current.stats()
                it = int(stats.get("iter_count", 0))
                iterations += it
                stages.append({"eps": eps, "status": stats.get("return_status", "?"), "iterations": it,
                               "success": bool(stats.get("success", False)), **({"end": "free"} if free_end else {})})
                if max_penetration is not None:
                    stages[-1]["max_penetration_m"] = None if np.isinf(factor) else float(max_penetration * factor)
                if pc.size:
                    stages[-1].update(f0=float(pc[0]), kappa=float(pc[1]))
                if stages[-1]["success"]:
                    break
            if interrupted:  # no stage epilogue for an aborted solve (it may have no stage yet)
                break
            tr.pc_value = pc
            if verbose and len(schedule) > 1:
                what = f"f0={pc[0]:g} N kappa={pc[1]:g} N/m" if pc.size else f"eps={eps:.0e}"
                print(f"  stage {what}: {stages[-1]['status']} after {it} iterations", flush=True)
            w0 = np.asarray(sol["x"]).ravel()
            lam_x, lam_g = sol["lam_x"], sol["lam_g"]
            if not stages[-1]["success"]:
                break
    solve_s = time.perf_counter() - t0
    solve_cpu_s = time.process_time() - cpu0  # this process's CPU time: the cost on an idle machine
    if pre is not None:  # the soft start is part of this solve: its time, iterations and stage
        solve_s += pre.solve_time_s
        solve_cpu_s += pre.solve_cpu_s
        iterations += pre.iterations
        stages.insert(0, {"contact": "soft", "eps": None, "status": pre.status, "iterations": pre.iterations,
                          "success": pre.converged, "used": warm_start is pre.trajectory})
    converged = bool(stages[-1]["success"])
    wv = np.asarray(sol["x"]).ravel()
    arrays = tr.unpack(wv)
    g = np.asarray(sol["g"]).ravel()
    kind = tr.g_kind
    max_defect = float(np.max(np.abs(g[kind == "defect"]))) if np.any(kind == "defect") else 0.0
    max_res = float(np.max(np.abs(g[kind == "dynamics"]))) * problem.robot.weight  # back to N
    prods = np.concatenate([arrays["products"].ravel(), arrays["products_mid"].ravel()])
    max_comp = float(np.max(np.maximum(prods, 0.0))) if prods.size else 0.0
    goal_err = _goal_error(problem, arrays["q"][-1])
    status = str(stages[-1]["status"])
    tol = problem.meta.get("goal_tolerance_m")
    failure = None
    if not converged:
        failure = f"the solver did not converge ({status})"
    elif tol is not None and not goal_err <= tol:
        failure = f"the plan ends {goal_err:.3f} m from the goal (tolerance {tol:g} m)"
    success = failure is None
    meta = dict(problem.meta)
    meta.update({
        "contact": problem.contact.name, "scheme": sch.name, "solver": solver, "status": status,
        "success": success, "converged": converged, "failure": failure, "iterations": iterations, "solve_time_s": solve_s, "solve_cpu_s": solve_cpu_s,
        "build_time_s": build_s, "build_reused": reused, "warm_duals": dual_start,
        "contact_schedule": schedule_used,
        "cost": float(sol["f"]), "nodes": problem.nodes, "duration": float(arrays["t"][-1]),
        "variable_dt": problem.variable_dt, "complementarity": complementarity if tr.n_products else None,
        "eps_final": schedule[-1][0] if tr.n_products else None,
        "contact_ties": contact_ties if tr.n_products and sch.uses_midpoint else None,
        "max_defect": max_defect, "max_dynamics_residual": max_res, "max_complementarity": max_comp,
        "goal_error_m": goal_err,
        "mjcf_file": f"{problem.robot.robot}/{problem.robot.path.name}",
        "mjcf_sha256": problem.robot.mjcf_sha256,
        "joint_names": problem.robot.joint_names, "actuator_names": problem.robot.actuator_names,
        "contact_sites": [c.name for c in problem.robot.contacts],
        "x_goal": problem.x_goal.tolist(),
        "soft_contact_params": (dict(problem.contact.constants(), f0=float(tr.pc_value[0]),
                                     kappa=float(tr.pc_value[1])) if tr.pc_value.size else
                                problem.contact.constants() if problem.contact.name == "soft" else None),
        "soft_stages": ([{k: st[k] for k in ("f0", "kappa", "status", "iterations")} for st in stages
                         if "f0" in st] if tr.pc_value.size else None),
        "max_penetration_m": max_penetration,
        "soft_start": ({"status": pre.status, "iterations": pre.iterations, "solve_time_s": pre.solve_time_s,
                        "used": warm_start is pre.trajectory} if pre is not None else None),
        "environment": environment(),
    })
    try:
        traj = Trajectory(t=arrays["t"], q=arrays["q"], v=arrays["v"], a=arrays["a"], u=arrays["u"],
                          contact_force=arrays["forces"], qfrc_external=arrays["f_ext"], meta=meta,
                          u_mid=arrays["u_mid"], contact_force_mid=arrays["forces_mid"],
                          nlp_x=wv, nlp_lam_x=np.asarray(sol["lam_x"]).ravel(), nlp_lam_g=np.asarray(sol["lam_g"]).ravel())
    except TrajectoryError as exc:  # a diverged solver iterate (NaN/inf): no plan, and not a success
        traj, success = None, False
        failure = failure or f"the solver's iterate is not a valid plan: {exc}"
        meta.update(success=False, failure=failure)
    return SolveResult(success=success, status=status, iterations=iterations, solve_time_s=solve_s,
                       solve_cpu_s=solve_cpu_s,
                       cost=float(sol["f"]), max_defect=max_defect, max_dynamics_residual=max_res,
                       max_complementarity=max_comp, goal_error_m=goal_err, trajectory=traj, stages=stages,
                       converged=converged, failure=failure)


def _solve_fixed_schedule(tr: Transcription, nlp_solver, held_solver, y, lam_x, lam_g, p, friction=True):
    """One IPOPT restart from (y, λ) with y's contact schedule fixed by bounds (see
    ``solve(contact_schedule=...)``): (the solution dict or None, iterations, status).
    None unless IPOPT converged and the point meets the full NLP's bounds."""
    g = np.asarray(nlp_solver.get_function("nlp_g")(y, p)).ravel()
    lbx, ubx, lbg, ubg, _ = tr.schedule_bounds(np.asarray(y).ravel(), g, friction)
    sol = held_solver(x0=y, lam_x0=lam_x, lam_g0=lam_g, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=p)
    stats = held_solver.stats()
    it, status = int(stats.get("iter_count", 0)), str(stats.get("return_status", "?"))
    if not stats.get("success", False):
        return None, it, status
    x, gs = np.asarray(sol["x"]).ravel(), np.asarray(sol["g"]).ravel()
    violation = max(np.max(tr.lbx - x), np.max(x - tr.ubx), np.max(tr.lbg - gs), np.max(gs - tr.ubg))
    if not violation <= SCHEDULE_TOLERANCE:
        return None, it, f"{status}, but {violation:.1e} outside the full NLP's bounds"
    return sol, it, status


def _goal_error(problem: Problem, q_final: np.ndarray) -> float:
    """Distance of the final base position (the goal dofs) to the goal, m."""
    dofs = problem.meta.get("goal_dofs")
    if not dofs:
        return float("nan")
    return float(np.linalg.norm(q_final[dofs] - problem.x_goal[dofs]))
