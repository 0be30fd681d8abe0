"""What each speed idea of issue 16 buys the planner, measured against the default in the same run.

    python -m benchmarks.planner_ideas build    [--robots R ...] [--repeats 3]
    python -m benchmarks.planner_ideas heap     [--robots R ...] [--repeats 3]
    python -m benchmarks.planner_ideas blas     [--robots R ...] [--repeats 2]
    python -m benchmarks.planner_ideas codegen  [--opt-levels -O0 ...]          # planar hop
    python -m benchmarks.planner_ideas options  [--repeats 1]                   # planar hop
    python -m benchmarks.planner_ideas coarse   [--coarse-nodes 20 30]          # planar hop
    python -m benchmarks.planner_ideas all --json results/planner_ideas.json

Every row is the default task of a robot, soft contact, Hermite-Simpson at the task's N, and
names its baseline (the same figure without the idea) from the same run:

* ``build`` — CasADi's build of the IPOPT solvers: a second solver (the homotopy's warm start)
  that generates its own derivative functions, against one given the first solver's
  (``trajopt.solve._derivatives_of``); the two must solve to the same point.
* ``heap`` — one solve in a child process with glibc's default malloc thresholds against one
  with ``trajopt.heap.keep_heap_memory`` (process-wide, hence the children), alternating:
  solve wall time, user and system CPU, minor page faults.
* ``blas`` — the solve in a child process with MUMPS's OpenBLAS on two threads against one
  (``trajopt.blas``), alternating, alone and as two children at once: solve wall and CPU time,
  iterations, whether the plans agree.
* ``codegen`` — the NLP's functions generated as C (``generate_dependencies``) and compiled by
  gcc: the compile time, and the Hessian / Jacobian evaluation and the IPOPT solve against
  CasADi's SX virtual machine. (Not cached: the source is 17 MB for the planar hop.)
* ``options`` — IPOPT's linear solvers and regularisation options: iterations, solve time,
  cost. HSL (``ma27``, ``ma57``) and Pardiso are not on this machine: their rows fail to load.
* ``coarse`` — a coarse solve (fewer nodes) as the fine solve's warm start, against the fine
  solve from the task's guess.

Times depend on the machine's load; ratios within one row are the figures to compare.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: IPOPT option sets measured by ``options`` (beside the defaults of trajopt.solve)
OPTION_SETS = {
    "linear solver spral": {"ipopt.linear_solver": "spral"},
    "linear solver ma27 (HSL)": {"ipopt.linear_solver": "ma27"},
    "linear solver pardiso": {"ipopt.linear_solver": "pardiso"},
    "perturb_dec_fact 0.1": {"ipopt.perturb_dec_fact": 0.1},
    "perturb_dec_fact 0.6": {"ipopt.perturb_dec_fact": 0.6},
    "perturb_inc_fact 3": {"ipopt.perturb_inc_fact": 3},
    "first_hessian_perturbation 1e-2": {"ipopt.first_hessian_perturbation": 1e-2},
    "neg_curv_test_tol 1e-12": {"ipopt.neg_curv_test_tol": 1e-12},
    "mumps scalings off": {"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0},
    "mu_init 1e-1": {"ipopt.mu_init": 1e-1},
    "mu_init 1e-3": {"ipopt.mu_init": 1e-3},
    "barrier_tol_factor 100": {"ipopt.barrier_tol_factor": 100},
}


def _transcription(robot: str):
    from trajopt.problem import Problem
    from trajopt.schemes import get_scheme
    from trajopt.transcription import Transcription

    return Transcription(Problem.for_task(robot, contact="soft"), get_scheme("hermite_simpson"))


def _args(tr, w0=None) -> dict:
    """One IPOPT call on the transcription's NLP with a free end (the first stage of solve)."""
    lbx, ubx = tr.free_end_bounds()
    return dict(x0=tr.initial_guess(None) if w0 is None else w0, lbx=lbx, ubx=ubx, lbg=tr.lbg, ubg=tr.ubg,
                p=tr.parameter_values(0.0))


def bench_build(robots, repeats: int) -> list[dict]:
    import casadi as ca

    from trajopt.solve import WARM_START_OPTIONS, _derivatives_of, _solver_options

    rows = []
    for robot in robots:
        tr = _transcription(robot)
        opts = _solver_options("ipopt", False, 3000)
        first_s, own_s, shared_s = [], [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            cold = ca.nlpsol("cold", "ipopt", tr.nlp, opts)
            first_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            own = ca.nlpsol("own", "ipopt", tr.nlp, {**opts, **WARM_START_OPTIONS})
            own_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            shared = ca.nlpsol("shared", "ipopt", tr.nlp, {**opts, **WARM_START_OPTIONS, **_derivatives_of(cold)})
            shared_s.append(time.perf_counter() - t0)
        # the two warm solvers restarted from the cold solution must agree bit for bit
        sol = cold(**_args(tr))
        restart = dict(_args(tr, sol["x"]), lam_x0=sol["lam_x"], lam_g0=sol["lam_g"])
        same = bool(np.array_equal(np.asarray(own(**restart)["x"]), np.asarray(shared(**restart)["x"])))
        row = {"idea": "warm solver reuses the cold solver's derivatives", "robot": robot, "repeats": repeats,
               "first_solver_build_s": statistics.median(first_s),
               "baseline_warm_build_s": statistics.median(own_s), "warm_build_s": statistics.median(shared_s),
               "ratio": statistics.median(shared_s) / statistics.median(own_s), "same_solution": same}
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


_HEAP_CHILD = """
import json, resource, sys, time
import trajopt.solve as S
from trajopt.problem import Problem
if sys.argv[2] == "default":
    S.keep_heap_memory = lambda: False
r0 = resource.getrusage(resource.RUSAGE_SELF)
r = S.solve(Problem.for_task(sys.argv[1]))
r1 = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"solve_s": r.solve_time_s, "user_s": r1.ru_utime - r0.ru_utime, "sys_s": r1.ru_stime - r0.ru_stime,
                  "minor_faults": r1.ru_minflt - r0.ru_minflt, "iterations": r.iterations, "cost": r.cost,
                  "max_rss_mb": r1.ru_maxrss / 1024}))
"""


def bench_heap(robots, repeats: int) -> list[dict]:
    rows = []
    for robot in robots:
        runs = {"default": [], "kept": []}
        for _ in range(repeats):
            for which in runs:
                out = subprocess.run([sys.executable, "-c", _HEAP_CHILD, robot, which], check=True,
                                     capture_output=True, text=True)
                runs[which].append(json.loads(out.stdout.strip().splitlines()[-1]))
        med = {w: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for w, rs in runs.items()}
        row = {"idea": "glibc keeps MUMPS's freed workspace (trajopt.heap)", "robot": robot, "repeats": repeats,
               "baseline": med["default"], "with_idea": med["kept"],
               "ratio": med["kept"]["solve_s"] / med["default"]["solve_s"],
               "same_plan": len({r["cost"] for rs in runs.values() for r in rs}) == 1}
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


_BLAS_CHILD = """
import json, sys
from assets.provenance import ipopt_version
ipopt_version()  # IPOPT loaded before the first solve, as in every benchmark process
import trajopt.blas as B
import trajopt.solve as S
from trajopt.problem import Problem
threads = int(sys.argv[2])
S.pin_blas_threads = lambda *_: B.pin_blas_threads(threads)  # solve's own pin, to this child's count
r = S.solve(Problem.for_task(sys.argv[1]))
print(json.dumps({"solve_s": r.solve_time_s, "cpu_s": r.solve_cpu_s, "iterations": r.iterations, "cost": r.cost,
                  "threads": B._casadi_openblas().openblas_get_num_threads(), "copies": len(B.mapped_casadi_openblas())}))
"""


def bench_blas(robots, repeats: int) -> list[dict]:
    """The default soft solve in a child with MUMPS's OpenBLAS on two threads (what every
    benchmark process ran until trajopt.blas pinned the right copy) against one (the pin),
    alternating: alone on the machine, and two such children at once (each with the same
    setting, as in a side-by-side benchmark run or two Ray workers)."""
    def children(robot, threads, count):
        procs = [subprocess.Popen([sys.executable, "-c", _BLAS_CHILD, robot, str(threads)], stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, text=True) for _ in range(count)]
        outs = [p.communicate()[0] for p in procs]
        if any(p.returncode for p in procs):
            raise RuntimeError(f"a BLAS child failed ({robot}, {threads} threads)")
        return [json.loads(out.strip().splitlines()[-1]) for out in outs]

    rows = []
    for load, count in (("alone", 1), ("side by side", 2)):
        for robot in robots:
            runs = {2: [], 1: []}
            for _ in range(repeats):
                for threads in runs:
                    runs[threads].extend(children(robot, threads, count))
            med = {n: {k: statistics.median(r[k] for r in rs) for k in ("solve_s", "cpu_s", "iterations")}
                   for n, rs in runs.items()}
            row = {"idea": f"MUMPS's OpenBLAS on one thread (trajopt.blas), {load}", "robot": robot,
                   "repeats": repeats, "processes": count, "baseline": med[2], "with_idea": med[1],
                   "ratio": med[1]["solve_s"] / med[2]["solve_s"],
                   "same_iterations": len({r["iterations"] for rs in runs.values() for r in rs}) == 1,
                   "cost_spread": float(np.ptp([r["cost"] for rs in runs.values() for r in rs])),
                   "threads_seen": sorted({r["threads"] for rs in runs.values() for r in rs})}
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def bench_codegen(opt_levels, robot: str = "planar_hopper") -> list[dict]:
    import casadi as ca

    from trajopt.solve import _solver_options

    tr = _transcription(robot)
    opts = _solver_options("ipopt", False, 3000)
    sx = ca.nlpsol("sx", "ipopt", tr.nlp, opts)
    args = _args(tr)
    lam = np.random.default_rng(0).normal(size=tr.lbg.size)

    def eval_ms(solver):
        H, J = solver.get_function("nlp_hess_l"), solver.get_function("nlp_jac_g")
        times = {}
        for name, call in (("hess", lambda: H(args["x0"], args["p"], 1.0, lam)), ("jac", lambda: J(args["x0"], args["p"]))):
            ts = []
            for _ in range(20):
                t0 = time.perf_counter()
                call()
                ts.append(time.perf_counter() - t0)
            times[name] = 1e3 * statistics.median(ts)
        return times

    def solve_with(solver):
        t0 = time.perf_counter()
        out = solver(**args)
        st = solver.stats()
        return {"solve_s": time.perf_counter() - t0, "iterations": st["iter_count"], "cost": float(out["f"]),
                "function_evals_s": sum(v for k, v in st.items() if k.startswith("t_wall_nlp"))}

    base_eval, base_solve = eval_ms(sx), solve_with(sx)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        here = os.getcwd()
        os.chdir(tmp)
        try:
            t0 = time.perf_counter()
            sx.generate_dependencies("nlp.c", {"with_header": False})
            generate_s = time.perf_counter() - t0
        finally:
            os.chdir(here)
        source = Path(tmp) / "nlp.c"
        for level in opt_levels:
            lib = Path(tmp) / f"nlp{level}.so"
            t0 = time.perf_counter()
            subprocess.run(["gcc", level, "-fPIC", "-shared", str(source), "-o", str(lib)], check=True)
            compile_s = time.perf_counter() - t0
            compiled = ca.nlpsol("c", "ipopt", str(lib), {k: v for k, v in opts.items() if k != "expand"})
            row = {"idea": f"generated C, gcc {level}", "robot": robot, "source_mb": source.stat().st_size / 2**20,
                   "generate_s": generate_s, "compile_s": compile_s,
                   "baseline_eval_ms": base_eval, "eval_ms": eval_ms(compiled),
                   "baseline_solve": base_solve, "solve": solve_with(compiled)}
            row["ratio"] = row["solve"]["solve_s"] / base_solve["solve_s"]
            rows.append(row)
            print(json.dumps(row), flush=True)
    return rows


def bench_options(repeats: int, robot: str = "planar_hopper") -> list[dict]:
    import casadi as ca

    from trajopt.solve import _solver_options

    tr = _transcription(robot)
    args = _args(tr)

    def run(extra):
        times, out = [], None
        for _ in range(repeats):
            try:
                solver = ca.nlpsol("o", "ipopt", tr.nlp, {**_solver_options("ipopt", False, 3000), **extra})
                t0 = time.perf_counter()
                sol = solver(**args)
                times.append(time.perf_counter() - t0)
                st = solver.stats()
            except RuntimeError as exc:  # an option this IPOPT does not have
                return {"error": str(exc).strip().splitlines()[-1][:160]}
            if not st["success"] and not np.isfinite(float(sol["f"])):  # e.g. a linear solver's library missing
                return {"error": st["return_status"]}
            out = {"success": bool(st["success"]), "iterations": st["iter_count"], "cost": float(sol["f"])}
        return {**out, "solve_s": statistics.median(times)}

    base = run({})
    rows = []
    for name, extra in OPTION_SETS.items():
        got = run(extra)
        row = {"idea": f"IPOPT {name}", "robot": robot, "repeats": repeats, "baseline": base, "with_idea": got,
               "ratio": got["solve_s"] / base["solve_s"] if "solve_s" in got else None}
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def bench_coarse(coarse_nodes, robot: str = "planar_hopper") -> list[dict]:
    from trajopt.problem import Problem
    from trajopt.solve import solve

    fine = Problem.for_task(robot)
    base = solve(fine)
    rows = []
    for n in coarse_nodes:
        coarse = solve(Problem.for_task(robot, nodes=n))
        warm = solve(fine, warm_start=coarse.trajectory)
        row = {"idea": f"warm start from a {n}-node solve", "robot": robot, "nodes": fine.nodes,
               "baseline": {"solve_s": base.solve_time_s, "iterations": base.iterations, "cost": base.cost},
               "coarse": {"solve_s": coarse.solve_time_s, "iterations": coarse.iterations, "cost": coarse.cost},
               "fine": {"solve_s": warm.solve_time_s, "iterations": warm.iterations, "cost": warm.cost,
                        "success": warm.success},
               "ratio": (coarse.solve_time_s + warm.solve_time_s) / base.solve_time_s}
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def main(argv=None) -> int:
    import assets

    parser = argparse.ArgumentParser(prog="python -m benchmarks.planner_ideas")
    parser.add_argument("what", choices=["build", "heap", "blas", "codegen", "options", "coarse", "all"])
    parser.add_argument("--robots", nargs="+", default=list(assets.ROBOTS), choices=list(assets.ROBOTS))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--opt-levels", nargs="+", default=["-O0"], help="codegen: gcc optimisation levels")
    parser.add_argument("--coarse-nodes", nargs="+", type=int, default=[20, 30])
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    from benchmarks.bench_planner import finish, machine
    from trajopt.blas import pin_blas_threads

    pin_blas_threads()  # as trajopt.solve does, for the rows that call IPOPT directly
    out = {"machine": machine()}
    if args.what in ("build", "all"):
        out["build"] = bench_build(args.robots, args.repeats)
    if args.what in ("heap", "all"):
        out["heap"] = bench_heap(args.robots, args.repeats)
    if args.what in ("blas", "all"):
        out["blas"] = bench_blas(args.robots, max(1, min(args.repeats, 2)))
    if args.what in ("codegen", "all"):
        out["codegen"] = bench_codegen(args.opt_levels)
    if args.what in ("options", "all"):
        out["options"] = bench_options(max(1, min(args.repeats, 3)))
    if args.what in ("coarse", "all"):
        out["coarse"] = bench_coarse(args.coarse_nodes)
    return finish(out, args.json)

if __name__ == "__main__":
    sys.exit(main())
