"""The soft contact's stiffness continuation (trajopt.solve.STIFFNESS_SCHEDULE, ``--stiffen``)."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from trajopt.contact import get_contact_model
from trajopt.model import RobotModel


def test_softplus_is_the_report_law_and_finite_when_stiff():
    """λ_n = f0 log2(1 + 2^(−κΦ/f0)) to 1e-12 where the textbook form is finite; at the last
    stage's constants and 5 cm of penetration (2^(κ|Φ|/f0) overflows) it is κ|Φ|, finite."""
    soft = get_contact_model("soft", RobotModel("planar_hopper"))
    gap = ca.SX.sym("gap")
    f = ca.Function("f", [gap], [soft.normal_force(gap)])
    for phi in np.linspace(-0.05, 0.05, 101):
        exact = soft.f0 * math.log2(1 + 2 ** (-soft.kappa * phi / soft.f0))
        assert float(f(phi)) == pytest.approx(exact, rel=1e-12, abs=1e-12)
    soft.set_constants(5.0, 3.16e5, soft.upsilon_hat)
    f = ca.Function("f", [gap], [soft.normal_force(gap)])
    df = ca.Function("df", [gap], [ca.jacobian(soft.normal_force(gap), gap)])
    assert float(f(-0.05)) == pytest.approx(3.16e5 * 0.05, rel=1e-9)
    assert float(df(-0.05)) == pytest.approx(-3.16e5, rel=1e-9)  # the spring's stiffness, no NaN
    assert float(f(0.0)) == pytest.approx(5.0)
    assert float(f(0.005)) < 1e-90  # 5 mm up: no force at a distance


@pytest.mark.slow
def test_stiffened_plan_has_no_force_at_a_distance():
    """The planar hop with --stiffen: the plan's law is the last stage's (meta), every stage
    converged and the force on a foot > 5 mm up vanishes. The deepest penetration on the
    interpolant does not shrink reliably (measured 2.9 → 3.7 cm with the default rate term,
    3.3 → 2.2 cm with midpoint_rate=True): the stiff ground is hit at single collocation points,
    and the interpolant dips between them; printed, not asserted."""
    from trajopt.audit import audit
    from trajopt.problem import Problem
    from trajopt.solve import STIFFNESS_SCHEDULE, solve

    plain = solve(Problem.for_task("planar_hopper", contact="soft"), scheme="hermite_simpson")
    stiff = solve(Problem.for_task("planar_hopper", contact="soft"), scheme="hermite_simpson",
                  stiffness_schedule=STIFFNESS_SCHEDULE)
    assert plain.success and stiff.success, stiff.status
    meta = stiff.trajectory.meta
    assert meta["soft_contact_params"]["kappa"] == pytest.approx(3.16e5)
    assert meta["soft_contact_params"]["f0"] == pytest.approx(5.0)
    # the schedule with a free end, then the rest continuation's stage on the stiffest ground
    assert len(meta["soft_stages"]) == len(STIFFNESS_SCHEDULE) + 1
    assert all(s["status"] == "Solve_Succeeded" for s in meta["soft_stages"])
    a_plain, a_stiff = audit(plain.trajectory), audit(stiff.trajectory)
    print("penetration", a_plain["max_penetration_m"], "->", a_stiff["max_penetration_m"])
    assert a_plain["off_ground_force_N"] > 10.0 and a_stiff["off_ground_force_N"] < 1e-6


def test_bounded_soft_plan_sinks_at_most_its_bound():
    """solve(max_penetration=5 mm): every node and midpoint of the soft plan within 5 mm of the
    ground (to IPOPT's constraint tolerance), the plan's own interpolant within 1 cm (the audit;
    the quarter-interval samples bound the Hermite cubic between the points), the bound named in
    the plan's meta — where the unbounded default plan of the same hop sinks 2.9 cm."""
    from trajopt.audit import audit
    from trajopt.problem import Problem
    from trajopt.solve import solve

    robot = RobotModel("planar_hopper")
    result = solve(Problem.for_task("planar_hopper"), max_penetration=0.005)
    assert result.success, result.failure
    plan = result.trajectory
    assert plan.meta["max_penetration_m"] == 0.005
    q_mid, _, _ = plan.sample((plan.t[:-1] + plan.t[1:]) / 2)
    gaps = np.array([robot.foot_heights(q) for q in np.vstack([plan.q, q_mid])])
    assert gaps.min() >= -0.005 - 1e-7
    assert gaps.min() <= -0.004  # the bound is active: the hop lands on it
    assert audit(plan, robot=robot)["max_penetration_m"] <= 0.01
    with pytest.raises(ValueError, match="soft contact"):
        solve(Problem.for_task("planar_hopper", contact="hard_noslip"), max_penetration=0.005)


@pytest.mark.slow
def test_stiffened_bounded_3d_hop_sinks_less_than_a_centimetre():
    """The 3D hopper's soft hop at 50 nodes (the task's default until 2026-12-18; 80 now) sinks
    9.6 cm on its interpolant with the MJCF's ground. With --stiffen --max-penetration 0.005
    the bound tightens with the stiffness (8, 4, 2, 1 × 5 mm); at 50 nodes the softest stage
    cannot stop its landing within 4 cm (measured: infeasible), so that stage is re-solved
    unbounded — the path this test exists for (at 80 nodes the first stage is feasible) — and
    the final plan is within 1 cm of the ground everywhere on its interpolant (measured
    5.0 mm). Those stages solve the free end; the rest continuation's stage (the last node a
    static equilibrium) keeps the final bound."""
    from trajopt.audit import audit
    from trajopt.problem import Problem
    from trajopt.solve import STIFFNESS_SCHEDULE, solve

    result = solve(Problem.for_task("hopper3d", nodes=50), stiffness_schedule=STIFFNESS_SCHEDULE,
                   max_penetration=0.005)
    assert result.success, result.failure
    first, retry = result.stages[0], result.stages[1]
    assert not first["success"] and first["max_penetration_m"] == pytest.approx(0.04)
    assert retry["success"] and retry["max_penetration_m"] is None and retry["kappa"] == first["kappa"]
    assert [st["max_penetration_m"] for st in result.stages[2:]] == pytest.approx([0.02, 0.01, 0.005, 0.005])
    assert [st.get("end") for st in result.stages] == ["free"] * 5 + [None]
    assert audit(result.trajectory)["max_penetration_m"] <= 0.01
