"""The planner's batch mode: the goal as an NLP parameter, the process's solver cache and the
plan library (trajopt.library)."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def test_goal_parameter_transcribes_the_same_nlp():
    """With the goal as a parameter the cost and constraints are those of the goal's numbers
    in the graph, to rounding (the sums run in another order), at a point away from the guess."""
    import casadi as ca

    from trajopt.problem import Problem
    from trajopt.schemes import get_scheme
    from trajopt.transcription import Transcription

    problem = Problem.for_task("planar_hopper", goal=[0.7], nodes=10)
    values = []
    for as_parameter in (False, True):
        tr = Transcription(problem, get_scheme("hermite_simpson"), goal_parameter=as_parameter)
        fg = ca.Function("fg", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["f"], tr.nlp["g"]])
        w = tr.initial_guess(None) + 0.01 * np.random.default_rng(0).standard_normal(tr.w.shape[0])
        values.append([np.asarray(v).ravel() for v in fg(w, tr.parameter_values(1e-3))])
        assert tr.nlp["p"].shape[0] == 1 + (tr.nx if as_parameter else 0)
    (f0, g0), (f1, g1) = values
    np.testing.assert_allclose(f1, f0, rtol=1e-12)
    np.testing.assert_allclose(g1, g0, rtol=1e-12, atol=1e-12)
    assert f0[0] > 1.0  # not a trivial point: the cost of a plan that has not moved yet


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """Three solves of one structure in one process (HS soft planar hop, default N): a library
    plan for goal 0.9 m, then goal 1.0 m from nothing and from the library, then goal 1.0 m
    from nothing again after the cache was emptied."""
    from trajopt.library import PlanLibrary, solve_from_library
    from trajopt.problem import Problem
    from trajopt.solve import SOLVER_CACHE, solve

    folder = tmp_path_factory.mktemp("library")
    SOLVER_CACHE.clear()
    source = solve(Problem.for_task("planar_hopper", goal=[0.9]), shared_build=True)
    assert source.success
    source.trajectory.save(folder / "hop_0.9.npz")
    np.savez(folder / "foreign.npz", x=np.zeros(3))  # not a plan: skipped
    cold = solve(Problem.for_task("planar_hopper", goal=[1.0]), shared_build=True)
    hits_after_cold, misses_after_cold = SOLVER_CACHE.hits, SOLVER_CACHE.misses
    library = PlanLibrary(folder)
    warm = solve_from_library(Problem.for_task("planar_hopper", goal=[1.0]), library)
    SOLVER_CACHE.clear()
    rebuilt = solve(Problem.for_task("planar_hopper", goal=[1.0]), shared_build=True)
    return {"folder": folder, "source": source, "cold": cold, "warm": warm, "rebuilt": rebuilt,
            "hits_after_cold": hits_after_cold,
            "misses_after_cold": misses_after_cold, "library": library}


def test_one_build_serves_every_goal_and_leaves_the_plan_as_it_was(batch):
    cold, rebuilt = batch["cold"], batch["rebuilt"]
    assert batch["source"].trajectory.meta["build_reused"] is False
    assert cold.trajectory.meta["build_reused"] is True and batch["hits_after_cold"] >= 1
    assert rebuilt.trajectory.meta["build_reused"] is False
    # the build from the cache is the solver itself: the same iterations to the same plan
    assert cold.iterations == rebuilt.iterations
    for name in ("q", "v", "u", "contact_force"):
        np.testing.assert_array_equal(getattr(cold.trajectory, name), getattr(rebuilt.trajectory, name))
    # two goals, one structure: one entry built (the second solve generated no derivatives)
    assert batch["misses_after_cold"] == 1


def test_a_library_start_reaches_the_goal_in_fewer_iterations(batch):
    cold, warm = batch["cold"], batch["warm"]
    assert cold.success and warm.success and warm.goal_error_m < 0.01
    assert warm.trajectory.meta["warm_start_from"]["file"] == "hop_0.9.npz"
    # a primal-dual restart from the neighbour's own NLP point: a few dozen iterations, not hundreds
    assert warm.trajectory.meta["warm_duals"] is True
    assert warm.iterations < 0.25 * cold.iterations, (warm.iterations, cold.iterations)
    assert warm.cost < 1.05 * cold.cost  # a plan as good (not a worse local optimum)
    assert "foreign.npz" in batch["library"].skipped


def test_restart_options_reach_only_their_own_restart_solver(batch):
    """``solve(restart_options=...)`` builds a restart solver of its own: an iteration cap given
    there stops that restart, and the library's default restart afterwards is the one of the
    fixture, iteration for iteration."""
    from trajopt.library import solve_from_library
    from trajopt.problem import Problem

    task = Problem.for_task("planar_hopper", goal=[1.0])
    capped = solve_from_library(task, batch["library"], restart_options={"ipopt.max_iter": 3})
    assert not capped.success and capped.iterations == 3 and "Maximum_Iterations" in capped.status
    again = solve_from_library(task, batch["library"])
    assert again.success and again.iterations == batch["warm"].iterations


def test_a_plan_file_keeps_its_nlp_solution(batch, tmp_path):
    """The NLP's primal-dual point survives the file, and its parts go together."""
    from trajopt.plan_meta import TrajectoryError
    from trajopt.trajectory import Trajectory

    plan = batch["source"].trajectory
    assert plan.nlp_x.shape == plan.nlp_lam_x.shape and plan.nlp_lam_g.ndim == 1
    back = Trajectory.load(plan.save(tmp_path / "p.npz"))
    for key in ("nlp_x", "nlp_lam_x", "nlp_lam_g"):
        np.testing.assert_array_equal(getattr(back, key), getattr(plan, key))
    with pytest.raises(TrajectoryError, match="go together"):
        dataclasses.replace(plan, nlp_lam_g=None)


def test_nearest_plan_matches_robot_task_and_contact(batch, tmp_path):
    from trajopt.library import PlanLibrary
    from trajopt.problem import Problem

    source = batch["source"].trajectory
    for goal in (0.4, 1.6):  # two more soft plans of the task, re-labelled copies
        t = dataclasses.replace(source, meta={**source.meta, "goal": [goal]})
        t.save(tmp_path / f"soft_{goal}.npz")
    hard = dataclasses.replace(source, meta={**source.meta, "goal": [1.5], "contact": "hard_noslip"})
    hard.save(tmp_path / "noslip_1.5.npz")
    library = PlanLibrary(tmp_path)
    assert library.nearest(Problem.for_task("planar_hopper", goal=[0.5]), "hermite_simpson").path.name == "soft_0.4.npz"
    assert library.nearest(Problem.for_task("planar_hopper", goal=[1.3]), "hermite_simpson").path.name == "soft_1.6.npz"
    # a hard problem takes the hard plan even where a soft one is nearer; Coulomb has none: soft
    assert (library.nearest(Problem.for_task("planar_hopper", goal=[0.5], contact="hard_noslip"), "hermite_simpson")
            .path.name == "noslip_1.5.npz")
    assert (library.nearest(Problem.for_task("planar_hopper", goal=[0.5], contact="hard_coulomb"), "hermite_simpson")
            .path.name == "soft_0.4.npz")
    assert library.nearest(Problem.for_task("biped"), "hermite_simpson") is None
    with pytest.raises(ValueError, match="is not a directory"):
        PlanLibrary(tmp_path / "soft_0.4.npz")


def test_command_line_solve_from_a_library(batch, tmp_path):
    out = tmp_path / "plan.npz"
    proc = subprocess.run([sys.executable, "-m", "trajopt", "solve", "--robot", "planar_hopper", "--goal-x", "0.95",
                           "--library", str(batch["folder"]), "--out", str(out), "--json"],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-800:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["success"] and summary["warm_start_from"]["goal"] == [0.9]
    assert summary["iterations"] < batch["cold"].iterations
    assert out.exists()
