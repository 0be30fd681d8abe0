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
