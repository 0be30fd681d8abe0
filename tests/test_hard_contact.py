"""Hard contacts as complementarity constraints and the report's experiments."""
from __future__ import annotations

import numpy as np
import pytest

from trajopt.model import RobotModel
from trajopt.problem import Problem
from trajopt.solve import solve


@pytest.fixture(scope="module")
def soft_plan():
    """The soft plan a hard solve's soft start makes: the hard problem's own, a free end."""
    result = solve(Problem.for_task("planar_hopper", contact="soft", end_at_rest=False), scheme="hermite_simpson")
    assert result.success
    return result.trajectory


@pytest.fixture(scope="module", params=["hard_noslip", "hard_coulomb"])
def hard_plan(request, soft_plan):
    problem = Problem.for_task("planar_hopper", contact=request.param)
    return request.param, solve(problem, scheme="hermite_simpson", warm_start=soft_plan)


def test_hard_plan_is_a_complementarity_solution(hard_plan):
    contact, result = hard_plan
    assert result.success, result.status
    traj = result.trajectory
    robot = RobotModel("planar_hopper")
    mu = robot.contacts[0].mu
    assert result.max_complementarity <= 1e-5
    gaps = np.array([robot.foot_heights(q)[0] for q in traj.q])
    assert gaps.min() >= -1e-3  # no penetration beyond 1 mm at the nodes
    F = traj.contact_force[:, 0]
    tol = 1e-6 * robot.weight  # the solver's constraint tolerance, in N
    assert np.all(F[:, 2] >= -tol)
    assert np.all(np.abs(F[:, 0]) <= mu * F[:, 2] + tol)  # inside the friction cone
    assert abs(traj.q[-1, 0] - 1.0) <= 0.02
    # contact forces only where the foot touches the ground (complementarity, in N·m)
    assert np.max(np.abs(gaps * F[:, 2])) <= 1e-5 * robot.weight


def test_hard_plan_is_physical_between_its_nodes(hard_plan):
    """The plan's own interpolant, finely sampled (trajopt.audit): no contact force on a foot
    in the air, the CoM in flight moved by gravity alone, no penetration beyond 1 cm. Before the
    stance ties the Coulomb plan moved its CoM 13.7 mm in 34 ms by a midpoint impulse while
    both nodes were in the air (measured 860 N on an off-ground foot, 1.06 m/s unexplained Δv)."""
    from trajopt.audit import audit

    contact, result = hard_plan
    traj = result.trajectory
    robot = RobotModel("planar_hopper")
    report = audit(traj, robot=robot)
    assert report["passed"], (report["failed_checks"], {k: v["value"] for k, v in report["checks"].items()})
    assert len(report["flight_phases"]) >= 2  # the hop's flights: before the first touch-down and after
    # a force at a midpoint only where the foot is on the ground at both of its interval's nodes
    gaps = np.array([robot.foot_heights(q)[0] for q in traj.q])
    pushing = traj.contact_force_mid[:, 0, 2] > 1e-3 * robot.weight
    assert pushing.any()
    assert np.max(np.maximum(gaps[:-1], gaps[1:])[pushing]) <= 1e-4


def test_hard_plan_first_flight_has_no_drift(hard_plan):
    """Hermite-Simpson with hard contact: the CoM in the first flight stays within 1 mm of its
    ballistic line (trajopt.audit.first_flight_drift). Measured 0.49 (noslip) and 0.63 mm
    (Coulomb); free of the stance ties the Coulomb plan drifted 3.7 mm (a midpoint impulse)."""
    from trajopt.audit import first_flight_drift

    drift, end = first_flight_drift(hard_plan[1].trajectory)
    assert end >= 0.15
    assert drift <= 1e-3, drift


@pytest.mark.slow
def test_first_flight_drift_per_contact_model_and_scheme():
    """Hermite-Simpson ≤ 1 mm for every contact model on the planar hop; backward Euler's drift
    printed beside it (first order: no bound asserted). Each plan as the CLI and the study make
    it (hard ones from their own free-end soft start). Measured (mm): HS soft 0.61, noslip 0.49,
    Coulomb 0.63; BE 1.81, 6.56, 5.40 (before the soft plans ended at rest, with
    midpoint_rate=True: HS 0.26, 0.27, 0.50); hard plans started from the soft plan that ends at
    rest drifted more (Coulomb 1.23 mm)."""
    from trajopt.audit import first_flight_drift

    rows = []
    for scheme in ("hermite_simpson", "backward_euler"):
        for contact in ("soft", "hard_noslip", "hard_coulomb"):
            result = solve(Problem.for_task("planar_hopper", contact=contact), scheme=scheme)
            assert result.success, (scheme, contact, result.status)
            drift, end = first_flight_drift(result.trajectory)
            rows.append((scheme, contact, drift, end))
            print(f"{scheme:16s} {contact:12s} first-flight CoM drift {1e3 * drift:.3f} mm (flight ends {end:.3f} s)")
    for scheme, contact, drift, _ in rows:
        if scheme == "hermite_simpson":
            assert drift <= 1e-3, (contact, drift)


def test_a_cold_hard_solve_starts_from_the_soft_plan(hard_plan):
    """Without a warm start, a hard-contact solve first solves the soft model (solve's
    soft_start): the same plan, to the bit, as solving soft and warm-starting by hand, with the
    soft stage's iterations and time counted in the result and named in the plan's meta."""
    contact, by_hand = hard_plan
    result = solve(Problem.for_task("planar_hopper", contact=contact), scheme="hermite_simpson")
    assert result.success, result.status
    assert result.stages[0]["contact"] == "soft" and result.stages[0]["used"]
    assert result.iterations == sum(st["iterations"] for st in result.stages)
    assert result.iterations > by_hand.iterations
    start = result.trajectory.meta["soft_start"]
    assert start["used"] and start["iterations"] == result.stages[0]["iterations"]
    np.testing.assert_array_equal(result.trajectory.q, by_hand.trajectory.q)
    np.testing.assert_array_equal(result.trajectory.contact_force, by_hand.trajectory.contact_force)


def test_backward_euler_hard_contact_lands_inelastically():
    """Report, "Approximation of inelastic collisions": with backward Euler the foot's normal
    velocity jumps to ~0 in the step after it reaches the ground (no bounce, no penetration).

    Backward Euler moves q_{k+1} = q_k + h v_{k+1}: the node that reaches the ground still
    carries the approach speed; the impulse h λ_{k+2} at the next node removes it."""
    result = solve(Problem.for_task("planar_hopper", contact="hard_noslip"), scheme="backward_euler")
    assert result.success, result.status
    traj = result.trajectory
    robot = RobotModel("planar_hopper")
    gaps = np.array([robot.foot_heights(q)[0] for q in traj.q])
    vz = np.array([np.asarray(robot.site_vel(q, v)).ravel()[2] for q, v in zip(traj.q, traj.v)])
    touchdown = int(np.argmax(gaps < 1e-4))
    assert touchdown > 0
    assert vz[touchdown] < -0.5                           # lands fast ...
    assert abs(vz[touchdown + 1]) < 0.05 * abs(vz[touchdown])  # ... and ≥ 95 % of it is gone one step later
    assert traj.contact_force[touchdown + 1, 0, 2] > 2 * robot.weight  # by an impulse-like force
    assert gaps.min() >= -1e-4


@pytest.mark.slow
def test_biped_steps_the_full_metre_with_hard_noslip():
    """The report's biped reached 0.65 m of 1 m; ours must reach ≥ 0.98 m."""
    soft = solve(Problem.for_task("biped", contact="soft"), scheme="hermite_simpson")
    assert soft.success
    result = solve(Problem.for_task("biped", contact="hard_noslip"), scheme="hermite_simpson",
                   warm_start=soft.trajectory)
    assert result.success, result.status
    assert result.trajectory.q[-1, 0] >= 0.98
    assert result.max_complementarity <= 1e-5


@pytest.mark.slow
def test_hopper3d_hops_diagonally_within_3cm():
    result = solve(Problem.for_task("hopper3d", contact="soft"), scheme="hermite_simpson")
    assert result.success, result.status
    final_xy = result.trajectory.q[-1, :2]
    assert np.linalg.norm(final_xy - np.array([0.5, 0.5])) <= 0.03
