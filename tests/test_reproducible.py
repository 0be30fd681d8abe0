"""The same inputs give the same plan in every process (trajopt.blas)."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from trajopt.blas import _casadi_openblas, pin_blas_threads


def test_the_planner_runs_casadis_blas_on_one_thread():
    from trajopt.problem import Problem
    from trajopt.solve import solve

    lib = _casadi_openblas()
    lib.openblas_set_num_threads(2)
    solve(Problem.for_task("planar_hopper", nodes=10), max_iter=1)
    assert lib.openblas_get_num_threads() == 1
    assert pin_blas_threads(1) == 1


def test_the_pin_reaches_the_blas_that_mumps_calls():
    """CasADi's wheel ships its OpenBLAS as three files, each mapped as its own library.
    IPOPT loaded first (as ``assets.provenance.ipopt_version`` does in every benchmark before
    its first solve), the pin must still reach the copy MUMPS calls: one copy in the process,
    on one thread, though the environment asks for two."""
    code = ("import ctypes, json, os; from assets.provenance import ipopt_version; ipopt_version(); "
            "from trajopt.blas import mapped_casadi_openblas; from trajopt.problem import Problem; "
            "from trajopt.solve import solve; solve(Problem.for_task('planar_hopper', nodes=10), max_iter=1); "
            "print(json.dumps({p: ctypes.CDLL(p, mode=os.RTLD_NOLOAD).openblas_get_num_threads() "
            "for p in mapped_casadi_openblas()}))")
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    env["OPENBLAS_NUM_THREADS"] = "2"
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True,
                         cwd=os.path.dirname(os.path.dirname(__file__)))
    threads = json.loads(out.stdout.strip().splitlines()[-1])
    assert len(threads) == 1 and list(threads.values()) == [1], threads


@pytest.mark.slow
def test_3d_plan_is_the_same_with_or_without_a_threaded_environment(tmp_path):
    """Ray workers run with OMP_NUM_THREADS=1, a shell without: before trajopt.blas the 3D
    hopper's soft hop took 442 iterations (cost 11.24) in one and 701 (cost 8.22) in the other.
    Now a solve in this process and one in a child with OMP_NUM_THREADS=1 give the same plan,
    bit for bit."""
    from trajopt.problem import Problem
    from trajopt.solve import solve

    here = solve(Problem.for_task("hopper3d"))
    code = ("import json, sys; from trajopt.problem import Problem; from trajopt.solve import solve; "
            "r = solve(Problem.for_task('hopper3d')); r.trajectory.save(sys.argv[1]); "
            "print(json.dumps({'iterations': r.iterations, 'cost': r.cost}))")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "child.npz")], env=env, check=True,
                         capture_output=True, text=True, cwd=os.path.dirname(os.path.dirname(__file__)))
    child = json.loads(out.stdout.strip().splitlines()[-1])
    assert child["iterations"] == here.iterations
    assert child["cost"] == here.cost
    from trajopt.trajectory import Trajectory
    np.testing.assert_array_equal(Trajectory.load(tmp_path / "child.npz").q, here.trajectory.q)


def test_a_warm_solver_given_the_cold_solvers_derivatives_takes_the_same_steps():
    """solve() builds the homotopy's warm-start solver from the cold solver's own derivative
    functions (trajopt.solve._derivatives_of) instead of generating them again: restarted from
    the same primal-dual point, it must take the same iterations to the same plan, bit for bit,
    as a solver that generated its own."""
    import casadi as ca

    from trajopt.problem import Problem
    from trajopt.schemes import get_scheme
    from trajopt.solve import WARM_START_OPTIONS, _derivatives_of, _solver_options
    from trajopt.transcription import Transcription

    # the rest continuation's two stages (trajopt.solve): a free end, then a_N = 0 from there
    tr = Transcription(Problem.for_task("planar_hopper", nodes=12), get_scheme("hermite_simpson"))
    lbx_free, ubx_free = tr.free_end_bounds()
    opts = _solver_options("ipopt", False, 3000)
    cold = ca.nlpsol("cold", "ipopt", tr.nlp, opts)
    p = tr.parameter_values(0.0)
    first = cold(x0=tr.initial_guess(None), p=p, lbx=lbx_free, ubx=ubx_free, lbg=tr.lbg, ubg=tr.ubg)
    assert cold.stats()["success"]
    restart = dict(x0=first["x"], lam_x0=first["lam_x"], lam_g0=first["lam_g"], p=p,
                   lbx=tr.lbx, ubx=tr.ubx, lbg=tr.lbg, ubg=tr.ubg)
    runs, hessians = [], []
    for name, extra in (("own", {}), ("shared", _derivatives_of(cold))):
        warm = ca.nlpsol(name, "ipopt", tr.nlp, {**opts, **WARM_START_OPTIONS, **extra})
        runs.append((np.asarray(warm(**restart)["x"]).ravel(), warm.stats()["iter_count"]))
        assert warm.stats()["success"]
        hessians.append(hash(warm.get_function("nlp_hess_l")))  # CasADi hashes the function object
    # the shared solver evaluates the cold solver's own Hessian object, the other one its own
    assert hessians == [hessians[0], hash(cold.get_function("nlp_hess_l"))] and hessians[0] != hessians[1]
    (x_own, it_own), (x_shared, it_shared) = runs
    assert it_own == it_shared > 1
    np.testing.assert_array_equal(x_own, x_shared)
