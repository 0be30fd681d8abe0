"""A hard restart on a neighbour's contact schedule (solve(contact_schedule=...),
Transcription.schedule_bounds): the schedule held by bounds alone, the plan a point of the
full NLP, the neighbour's contact sequence kept, its cost that of the full restart."""
from __future__ import annotations

import numpy as np
import pytest

ROBOT, CONTACT = "planar_hopper", "hard_coulomb"


@pytest.fixture(scope="module")
def restarts():
    """A hard Coulomb plan for goal 0.9 m solved from nothing (the solvers built once), then the
    task for goal 1.0 m restarted from its primal-dual point in each contact-schedule mode."""
    from trajopt.problem import Problem
    from trajopt.solve import SOLVER_CACHE, solve

    SOLVER_CACHE.clear()
    source = solve(Problem.for_task(ROBOT, contact=CONTACT, goal=[0.9]), shared_build=True)
    assert source.success
    out = {"source": source}
    for mode in ("free", "stance", "full"):
        out[mode] = solve(Problem.for_task(ROBOT, contact=CONTACT, goal=[1.0]), warm_start=source.trajectory,
                          warm_duals=True, shared_build=True, contact_schedule=mode)
    return out


def _nlp_rows(plan):
    """(transcription, its g at the plan's NLP point) for a planar Coulomb plan of goal 1.0."""
    import casadi as ca

    from trajopt.problem import Problem
    from trajopt.schemes import get_scheme
    from trajopt.transcription import Transcription

    tr = Transcription(Problem.for_task(ROBOT, contact=CONTACT, goal=[1.0]), get_scheme("hermite_simpson"),
                       goal_parameter=True)
    g = ca.Function("g", [tr.nlp["x"], tr.nlp["p"]], [tr.nlp["g"]])
    return tr, np.asarray(g(plan.nlp_x, tr.parameter_values(1e-6))).ravel()


def test_the_neighbour_meets_the_bounds_of_its_own_schedule(restarts):
    """Every factor the schedule fixes to zero is zero in the plan it was read from (to the
    relaxation: a product ≤ ε = 1e-6 leaves the smaller factor ≤ 1e-3), and the products
    left as constraints are only Coulomb's friction pairs in stance ("stance")."""
    warm = restarts["source"].trajectory
    tr, g = _nlp_rows(warm)
    y = warm.nlp_x
    for friction in (True, False):
        lbx, ubx, lbg, ubg, dropped = tr.schedule_bounds(y, g, friction=friction)
        fixed_x = (lbx == ubx) & (tr.lbx != tr.ubx)
        fixed_g = (lbg == ubg) & (tr.lbg != tr.ubg)
        assert fixed_x.sum() > 0 and fixed_g.sum() > 0
        assert np.max(np.abs(y[fixed_x])) < 1e-3
        assert np.max(np.abs(g[fixed_g])) < 1e-3
        assert set(tr.g_kind[fixed_g]) == {"contact"}
        comp = tr.g_kind == "complementarity"
        assert dropped[comp].all() == friction and not dropped[~comp].any()


@pytest.mark.parametrize("mode", ["stance", "full"])
def test_a_restart_on_the_schedule_is_a_plan_of_the_full_nlp(restarts, mode):
    """Solved on the neighbour's schedule, the plan converged without a restart of the full NLP,
    meets its complementarity (≤ ε = 1e-6), reaches the goal, keeps the neighbour's stance and
    flight at every point, and costs within 1 % of the full restart's plan, in fewer
    iterations (planar Coulomb, measured from the library's goal-0.8 plan: full 37, stance 113
    against 299)."""
    r, free, warm = restarts[mode], restarts["free"], restarts["source"].trajectory
    assert r.success and free.success
    assert [st.get("schedule") for st in r.stages] == [mode]
    assert r.trajectory.meta["contact_schedule"] == mode and free.trajectory.meta["contact_schedule"] == "free"
    assert r.max_complementarity <= 1e-6 + 1e-8
    assert r.goal_error_m < 0.02
    assert r.cost <= 1.01 * free.cost
    assert r.iterations < free.iterations
    # the same contact sequence: λ_n = 0 where the neighbour flew, Φ = 0 where it stood
    tr, g_warm = _nlp_rows(warm)
    lbx, ubx, lbg, ubg, _ = tr.schedule_bounds(warm.nlp_x, g_warm, friction=(mode == "full"))
    _, g_new = _nlp_rows(r.trajectory)
    stand = (lbg == ubg) & (tr.lbg != tr.ubg)
    assert np.max(np.abs(g_new[stand])) < 1e-7
    flown = (lbx == ubx) & (tr.lbx != tr.ubx)
    assert np.all(r.trajectory.nlp_x[flown] == 0.0)


def test_an_unknown_schedule_is_refused_before_any_work():
    from trajopt.problem import Problem
    from trajopt.solve import solve

    with pytest.raises(ValueError, match="unknown contact schedule 'sometimes'; allowed: free, stance, full"):
        solve(Problem.for_task(ROBOT, contact=CONTACT), contact_schedule="sometimes")


def test_the_command_line_restarts_a_library_plan_on_its_schedule(restarts, tmp_path):
    """``trajopt solve --library DIR`` on a hard contact holds the library plan's contact schedule
    by default and says so in ``--json``; ``--contact-schedule free`` restarts the full NLP."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "lib").mkdir()
    restarts["source"].trajectory.save(tmp_path / "lib" / "coulomb_0.9.npz")
    answers = {}
    for extra in ([], ["--contact-schedule", "free"]):
        proc = subprocess.run([sys.executable, "-m", "trajopt", "solve", "--robot", ROBOT, "--contact", CONTACT,
                               "--goal-x", "1.0", "--library", str(tmp_path / "lib"), "--json",
                               "--out", str(tmp_path / f"plan{len(extra)}.npz")] + extra,
                              capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1], timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        answers[tuple(extra)] = json.loads(proc.stdout.strip().splitlines()[-1])
    held, free = answers[()], answers[("--contact-schedule", "free")]
    assert held["contact_schedule"] == "full" and free["contact_schedule"] == "free"
    assert held["success"] and free["success"]
    assert held["warm_start_from"]["file"] == "coulomb_0.9.npz"
    assert held["iterations"] < free["iterations"]
    assert held["max_complementarity"] <= 1e-6 + 1e-8


def test_a_held_schedule_that_does_not_converge_hands_over_to_the_full_restart(restarts, monkeypatch):
    """Capped at one iteration the held try fails; the full NLP is then restarted from the
    neighbour's point and gives the free restart's plan, the try's iteration counted."""
    import trajopt.solve as solve_module
    from trajopt.problem import Problem

    monkeypatch.setattr(solve_module, "SCHEDULE_MAX_ITER", 1)
    r = solve_module.solve(Problem.for_task(ROBOT, contact=CONTACT, goal=[1.0]), warm_start=restarts["source"].trajectory,
                           warm_duals=True, shared_build=True, contact_schedule="full")
    free = restarts["free"]
    assert r.success and r.trajectory.meta["contact_schedule"] == "free"
    assert r.stages[0] == {"schedule": "full", "eps": 1e-6, "status": "Maximum_Iterations_Exceeded",
                           "iterations": 1, "success": False}
    assert r.iterations == 1 + free.iterations
    assert abs(r.cost - free.cost) <= 1e-9 * abs(free.cost)
