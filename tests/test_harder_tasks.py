"""Tasks harder than the report's, planned with no contact schedule given: the planar hopper's
``hop_far`` (3 m) and the biped's ``walk`` (3 m). The planner must find the gait itself; the
tests count it on the plan's own interpolant (foot gap from MuJoCo's kinematics of the planned
configurations)."""
from __future__ import annotations

import numpy as np
import pytest

from assets.tasks import get_task
from validate.metrics import alternations, footstep_sequence, plan_stance_phases


def test_the_new_tasks_are_environment_options():
    import gymnasium

    import envs  # noqa: F401

    for env_id, task, goal in (("PlanarHopper-v0", "hop_far", 3.0), ("PointFootBiped-v0", "walk", 3.0)):
        env = gymnasium.make(env_id, task=task).unwrapped
        assert env.task.name == task and env.goal.tolist() == [goal] and env.task.duration == 4.0
    with pytest.raises(ValueError, match="unknown task 'moonwalk'"):
        gymnasium.make("PointFootBiped-v0", task="moonwalk")
    assert get_task("planar_hopper").name == "hop_forward"  # the default stays the report's


def test_step_up_is_an_environment_option_with_the_step_in_its_scene():
    """``task="step_up"`` loads ``terrain/scene_step.xml``: MuJoCo's own contact then holds the
    standing hopper on the step's top (goal state: 10 cm higher), where the flat scene has no step."""
    import gymnasium
    import mujoco

    import envs  # noqa: F401

    env = gymnasium.make("PlanarHopper-v0", task="step_up").unwrapped
    assert mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_GEOM, "step") >= 0
    x_goal = env.task.goal_state(env.goal)
    assert x_goal[1] == pytest.approx(get_task("planar_hopper").q_stand[1] + 0.1)
    flat = gymnasium.make("PlanarHopper-v0").unwrapped
    assert mujoco.mj_name2id(flat.model, mujoco.mjtObj.mjOBJ_GEOM, "step") < 0
    heights = []
    for e, x in ((env, x_goal), (flat, flat.task.goal_state(flat.goal))):
        e.reset(seed=0)
        e.set_state(x[:5], x[5:])
        for _ in range(50):  # 0.5 s, the controls held at the goal's (the leg spring sags)
            e.do_simulation(np.array([0.0, x[4]]), e.frame_skip)
        heights.append(e.data.qpos[1])
    assert heights[0] - heights[1] == pytest.approx(0.1, abs=2e-3)  # on the step's top, not through it


def _solve(robot, task, contact="soft"):
    from trajopt.problem import Problem
    from trajopt.solve import solve

    result = solve(Problem.for_task(robot, task, contact=contact), scheme="hermite_simpson")
    assert result.success, result.failure
    return result.trajectory


@pytest.mark.slow
def test_hop_far_finds_three_or_more_flight_phases_and_ends_at_rest():
    plan = _solve("planar_hopper", "hop_far")
    stances = plan_stance_phases(plan)[0]
    flights = len(stances) - 1 + (plan.q[0, 1] > plan.q[-1, 1])  # gaps between stances, + the start in the air
    assert flights >= 3, stances
    assert abs(plan.q[-1, 0] - 3.0) < get_task("planar_hopper", "hop_far").goal_tolerance
    assert np.linalg.norm(plan.v[-1, :2]) < 0.05  # at rest


@pytest.fixture(scope="module")
def walk_plans():
    """The walk's soft plan and its hard_noslip plan as the CLI and the study make them (the hard
    one from ``solve``'s own soft start, a free-end soft plan)."""
    return {"soft": _solve("biped", "walk"), "hard_noslip": _solve("biped", "walk", "hard_noslip")}


def _footsteps(plan):
    """The plan's footsteps ("L"/"R" in time order): loaded stances that land ≥ 5 cm from the
    foot's previous foothold."""
    return footstep_sequence(plan, plan_stance_phases(plan, min_force_N=5.0))


@pytest.mark.slow
@pytest.mark.parametrize("contact", ["soft", "hard_noslip"])
def test_walk_reaches_three_metres_in_four_or_more_steps_and_ends_at_rest(walk_plans, contact):
    plan = walk_plans[contact]
    assert len(_footsteps(plan)) >= 4, _footsteps(plan)
    assert abs(plan.q[-1, 0] - 3.0) < get_task("biped", "walk").goal_tolerance
    assert np.linalg.norm(plan.v[-1, :2]) < 0.05


@pytest.mark.slow
def test_the_soft_walk_mostly_alternates_feet(walk_plans):
    """Soft contact lets a foot slide and push from above the ground, so a few steps repeat a
    foot (measured RLRLLRRLRLRLL: 9 of 12 changes, the last a shuffle into the rest pose); with
    the report's running cost (10 on the distance to the goal) and the gliding guess it was
    RLRRL, a lunge."""
    steps = _footsteps(walk_plans["soft"])
    assert alternations(steps) >= 0.75 * (len(steps) - 1), steps


@pytest.mark.slow
def test_the_hard_walk_alternates_feet_and_passes_the_audit(walk_plans):
    """No slip, no force at a distance: a gait of alternating footsteps (measured RLRLRLRL) that
    is physical between its nodes too (the plan audit: penetration, off-ground force, flight
    momentum, friction cone, complementarity)."""
    from trajopt.audit import audit

    plan = walk_plans["hard_noslip"]
    steps = _footsteps(plan)
    assert len(steps) >= 6 and alternations(steps) == len(steps) - 1, steps
    verdict = audit(plan)
    assert verdict["passed"], verdict["failed_checks"]


@pytest.fixture(scope="module")
def step_plans():
    """The step-up plans, soft and hard_noslip, as the study and ``trajopt solve`` make them: the
    hard cell from ``solve``'s own soft start (a free-end soft solve). Warm-started from the soft
    plan that ends at rest, it converged 8.2 cm short of the goal (tolerance 5 cm); from the
    guess alone it ran out of iterations."""
    return {"soft": _solve("planar_hopper", "step_up", "soft"),
            "hard_noslip": _solve("planar_hopper", "step_up", "hard_noslip")}


@pytest.mark.slow
@pytest.mark.parametrize("contact", ["soft", "hard_noslip"])
def test_step_up_hops_over_the_edge_and_ends_at_rest_on_top(step_plans, contact):
    """The planner finds the hop onto the step (no contact schedule): a stance on the floor
    before the step's face (x < 0.6 m), stances on the top (foot sphere centre at 0.12 m) and a
    final rest at x = 1 m, 10 cm up. The hard plan's feet clear the step's edge between the
    nodes too (the interpolant sampled by the audit: penetration ≤ 1 cm, measured 9 mm; without
    the transcription's TERRAIN_SAMPLES the cubic cut the edge by 2.4 cm), and no force acts on
    a foot off the ground."""
    from trajopt.audit import audit
    from trajopt.model import RobotModel

    plan = step_plans[contact]
    robot = RobotModel("planar_hopper", scene="terrain/scene_step.xml")
    feet = np.array([np.asarray(robot.site_pos(q)).ravel() for q in plan.q])
    gaps = np.array([robot.foot_heights(q)[0] for q in plan.q])
    stance = gaps < 0.01
    assert np.any(stance & (feet[:, 0] < 0.6) & (feet[:, 2] < 0.05)), "no stance on the floor before the step"
    on_top = stance & (feet[:, 0] > 0.6) & (feet[:, 2] > 0.09)
    assert on_top[-5:].all(), feet[-5:]
    assert abs(plan.q[-1, 0] - 1.0) < 0.05
    assert plan.q[-1, 1] == pytest.approx(get_task("planar_hopper").q_stand[1] + 0.1, abs=0.02)
    assert np.linalg.norm(plan.v[-1, :2]) < 0.05
    if contact == "hard_noslip":
        checks = audit(plan)["checks"]
        for name in ("penetration", "off_ground_force", "complementarity", "friction_cone"):
            assert checks[name]["passed"], (name, checks[name])


@pytest.mark.slow
def test_mpc_lands_the_step_up_plan_on_the_step_in_mujoco(step_plans):
    """Replayed in MuJoCo (its own box contact), the hard_noslip step-up plan tracked by MPC ends
    on the step within 5 cm of the goal without falling (measured 2026-12-17 by replaying such a
    plan: 3–11 mm under all six variants; the study's table ``harder_tasks``: 6/6 within 5 cm),
    where open loop leaves the plan by 0.25 m (0.72 m off at the end). At rest at
    t_f (the success bar) it was in 1 of 6 variants: MPC keeps hopping in place, as on the 3D
    hopper (the MPC issue)."""
    from validate.replay import replay

    plan = step_plans["hard_noslip"]
    mpc = replay(plan, "mpc", "mujoco").metrics
    assert not mpc["stopped"] and mpc["final_goal_error_m"] < 0.05, mpc
    ol = replay(plan, "open_loop", "mujoco").metrics
    assert ol["stopped"] and ol["final_goal_error_m"] > 0.2


@pytest.mark.slow
def test_hop_around_passes_its_waypoint_and_returns():
    """``hop_around``: the 3D hopper is held to pass within the goal tolerance of (1, 0) at the
    node nearest t = 1.5 s (a hard constraint of the transcription) and to end at rest at
    (0, 0.5). Measured 2026-12-17 (soft Hermite-Simpson, 75 nodes): 30 s idle
    (``bench_planner tasks``), 36–44 s under load; the plan passed through (0.95, 0.05), on
    the tolerance box's corner."""
    import gymnasium

    import envs  # noqa: F401

    task = get_task("hopper3d", "hop_around")
    assert gymnasium.make("Hopper3D-v0", task="hop_around").unwrapped.goal.tolist() == [0.0, 0.5]
    plan = _solve("hopper3d", "hop_around")
    (tw, xy), = task.waypoints
    k = int(np.argmin(np.abs(plan.t - tw)))
    assert np.all(np.abs(plan.q[k, :2] - np.array(xy)) <= task.goal_tolerance + 1e-6), plan.q[k, :2]
    assert np.linalg.norm(plan.q[-1, :2] - np.array(task.goal)) < task.goal_tolerance
    assert np.linalg.norm(plan.v[-1, :3]) < 0.05
    assert np.max(plan.q[:, 0]) > 0.9  # it really went out to x = 1
