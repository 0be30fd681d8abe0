"""The report's force laws in envs/contact_variants.py, and that they act where they should."""
from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import assets
from assets.tasks import get_task
from envs.contact_variants import (make_contact, smooth_stop_force, softplus_normal_force,
                                   spring_damper_force, tanh_friction_force)

F0, KAPPA, UHAT = 20.0, 20000.0, 0.05  # the hoppers' <numeric name="soft_contact">


def test_softplus_normal_force_limits():
    assert softplus_normal_force(0.0, F0, KAPPA) == pytest.approx(F0)  # f0 log2(2)
    # deep in the ground it is the linear spring −κΦ (2^-50 below double precision)
    assert softplus_normal_force(-0.05, F0, KAPPA) == pytest.approx(KAPPA * 0.05, rel=1e-12)
    # 1 cm above the ground: f0 log2(1 + 2^-10) = 0.028 N
    assert softplus_normal_force(0.01, F0, KAPPA) == pytest.approx(F0 * np.log2(1 + 2.0 ** -10))
    assert np.isfinite(softplus_normal_force(-100.0, F0, KAPPA))  # no overflow
    assert softplus_normal_force(100.0, F0, KAPPA) == 0.0


@settings(max_examples=200, deadline=None)
@given(st.floats(-0.5, 0.5))
def test_the_simulators_scalar_softplus_equals_the_array_law(phi):
    """The external variants' per-step path (math on Python floats) computes the same force as
    the documented array function, to rounding."""
    from envs.contact_variants import _softplus_normal_force_scalar

    a = float(softplus_normal_force(phi, F0, KAPPA))
    assert _softplus_normal_force_scalar(phi, F0, KAPPA) == pytest.approx(a, rel=1e-13, abs=1e-300)


@settings(max_examples=200, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5))
def test_softplus_is_positive_and_decreasing(phi, dphi):
    a = softplus_normal_force(phi, F0, KAPPA)
    b = softplus_normal_force(phi + abs(dphi), F0, KAPPA)
    assert a >= 0 and b <= a
    assert a >= -KAPPA * phi - 1e-12 * abs(KAPPA * phi)  # above its asymptote


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 1e4), st.floats(-10, 10))
def test_tanh_friction_is_odd_bounded_and_opposes_sliding(ln, v):
    f = tanh_friction_force(ln, v, 0.8, UHAT)
    assert abs(f) <= 0.8 * ln + 1e-12
    assert f * v <= 0
    assert tanh_friction_force(ln, -v, 0.8, UHAT) == pytest.approx(-f)


def test_tanh_friction_slope_at_zero_is_mu_lambda_over_uhat():
    eps = 1e-7
    slope = -tanh_friction_force(100.0, eps, 0.8, UHAT) / eps
    assert slope == pytest.approx(0.8 * 100.0 / UHAT, rel=1e-6)


def test_spring_damper_is_the_reports_if_then_law():
    v = np.array([0.3, -0.2, -1.0])
    assert np.array_equal(spring_damper_force(0.001, v, 2e4, 100.0), np.zeros(3))
    f = spring_damper_force(-0.004, v, 2e4, 100.0)
    assert np.allclose(f, [-30.0, 20.0, 2e4 * 0.004 + 100.0])


def test_smooth_stop_is_off_in_the_stroke_and_a_spring_damper_beyond_it():
    k, b, ks, lo, hi = 20000.0, 150.0, 2000.0, -0.12, 0.05
    assert abs(smooth_stop_force(-0.03, 0.5, lo, hi, k, b, ks)) < 1e-30
    # 1 cm beyond the upper end: σ = (1 + tanh 20)/2 = 1 − 4e-18
    assert smooth_stop_force(hi + 0.01, 0.2, lo, hi, k, b, ks) == pytest.approx(-k * 0.01 - b * 0.2)
    assert smooth_stop_force(lo - 0.01, -0.2, lo, hi, k, b, ks) == pytest.approx(k * 0.01 + b * 0.2)
    # exactly at an end the blend is one half
    assert smooth_stop_force(hi, 1.0, lo, hi, k, b, ks) == pytest.approx(-0.5 * b, rel=1e-9)


@pytest.mark.parametrize("name", ["smooth", "spring_damper"])
@pytest.mark.parametrize("robot", list(assets.ROBOTS))
def test_external_force_acts_at_the_foot_site(robot, name):
    """The generalised force of xfrc_applied (a force and torque at the body's centre of mass)
    equals J_site(q)ᵀ F for the applied F: the torque arm is right."""
    m = mujoco.MjModel.from_xml_path(str(assets.mjcf_path(robot)))
    variant = make_contact(name, m)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    d.qpos[:] = rng.uniform(-0.3, 0.3, m.nq)
    d.qvel[:] = rng.uniform(-1, 1, m.nv)
    # push every foot 5 mm into the ground
    mujoco.mj_kinematics(m, d)
    d.qpos[get_height_dof(robot)] -= d.site_xpos[variant.site_ids, 2].min() - 0.02 + 0.005
    mujoco.mj_step1(m, d)
    variant.apply(m, d)
    qfrc = np.zeros(m.nv)
    for b in range(m.nbody):
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jacp, jacr, d.xipos[b], b)
        qfrc += jacp.T @ d.xfrc_applied[b, :3] + jacr.T @ d.xfrc_applied[b, 3:]
    expected = np.zeros(m.nv)
    for s, f in zip(variant.site_ids, variant.last_force):
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jac, None, s)
        expected += jac.T @ f
    assert np.abs(variant.last_force).max() > 1.0
    assert np.allclose(qfrc, expected, atol=1e-9)


def get_height_dof(robot):
    return get_task(robot).height_dof


@pytest.mark.parametrize("name", ["smooth", "spring_damper"])
def test_ground_carries_the_weight_at_rest(name):
    env = gym.make("PlanarHopper-v0", sim_contact=name, reset_noise_scale=0.0, initial_height=0.05,
                   disable_env_checker=True)
    u = env.unwrapped
    env.reset(seed=0)
    for _ in range(800):
        env.step(np.zeros(2))
    weight = u.model.body_subtreemass[0] * 9.81
    assert u.contact.last_force[0, 2] == pytest.approx(weight, rel=1e-3)
    assert abs(u.contact.last_force[0, 0]) < 1e-3
    if name == "smooth":
        assert abs(u.contact.last_stop_force[0]) < 1e-6  # the leg rests mid-stroke
        assert u.model.opt.timestep * u.substeps == pytest.approx(0.002) and u.dt == pytest.approx(0.01)
    env.close()


def _foot_vx_alternation(upsilon_hat, substeps=None):
    """Fraction of physics steps at which the foot's x velocity reverses its change, in a
    sideways-loaded stance (leg tilted 0.1 rad), smooth variant, 0.05-0.2 s after touching."""
    m = mujoco.MjModel.from_xml_path(str(assets.mjcf_path("planar_hopper")))
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "soft_contact")
    m.numeric_data[m.numeric_adr[i] + 2] = upsilon_hat
    variant = make_contact("smooth", m)
    chosen = variant.substeps
    if substeps is not None:
        m.opt.timestep = m.opt.timestep * chosen / substeps
    d = mujoco.MjData(m)
    task = get_task("planar_hopper")
    d.qpos[:] = task.q_stand
    d.qpos[3] = 0.1
    vel, vx = np.zeros(6), []
    for _ in range(int(round(0.2 / m.opt.timestep))):
        mujoco.mj_step1(m, d)
        variant.apply(m, d)
        mujoco.mj_step2(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, variant.site_ids[0], vel, 0)
        vx.append(vel[3])
    dv = np.diff(np.array(vx[int(round(0.05 / m.opt.timestep)):]))
    return chosen, float(np.mean(np.sign(dv[1:]) != np.sign(dv[:-1])))


def test_substep_rule_removes_the_tanh_friction_chatter():
    """With a sharp tanh (υ̂ = 0.05 m/s: slope ≈ 1000 N·s/m on a ≈ 0.7 kg foot) one explicit
    update per 2 ms flips the foot velocity nearly every step; the rule's substeps do not."""
    chosen, alternating = _foot_vx_alternation(0.05)
    assert chosen >= 3
    _, forced = _foot_vx_alternation(0.05, substeps=1)
    assert forced > 0.5
    assert alternating < 0.05


@pytest.mark.parametrize("name", ["smooth", "spring_damper"])
@pytest.mark.parametrize("robot", list(assets.ROBOTS))
def test_substeps_meet_the_explicit_update_limits(robot, name):
    m = mujoco.MjModel.from_xml_path(str(assets.mjcf_path(robot)))
    h0 = m.opt.timestep
    variant = make_contact(name, m)
    assert m.opt.timestep * variant.substeps == pytest.approx(h0)
    for law, c, k, mass in variant.explicit_laws(m):
        assert c * m.opt.timestep / mass <= 0.8 + 1e-12, law
        assert np.sqrt(k / mass) * m.opt.timestep <= 0.5 + 1e-12, law


def test_smooth_variant_and_planner_soft_model_apply_the_same_dissipative_law():
    """The matched case stays matched with the Hunt–Crossley dissipation: at random states of the
    planar hopper (foot from 2 cm above to 3 cm into the ground, normal velocity ±2 m/s) the
    ``smooth`` variant's foot force equals the planner's soft-contact force (CasADi) to 1e-9 N, and
    the dissipation does what it says (more force approaching, less leaving, the report's law at
    rest)."""
    import casadi as ca

    from envs.contact_variants import dissipation_factor
    from trajopt.contact import get_contact_model
    from trajopt.model import RobotModel

    robot = RobotModel(assets.mjcf_path("planar_hopper"))
    soft = get_contact_model("soft", robot)
    assert soft.dissipation > 0
    q, v = ca.SX.sym("q", robot.nq), ca.SX.sym("v", robot.nv)
    planner_force = ca.Function("F", [q, v], [soft.forces(q, v, ca.SX.zeros(0))])
    m = mujoco.MjModel.from_xml_path(str(assets.mjcf_path("planar_hopper")))
    variant = make_contact("smooth", m)
    assert variant.dissipation == soft.dissipation
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    task = get_task("planar_hopper")
    for _ in range(50):
        d.qpos[:] = task.q_stand
        d.qpos[1] += rng.uniform(-0.03, 0.02)
        d.qpos[2:] += rng.uniform(-0.2, 0.2, size=3)
        d.qvel[:] = rng.uniform(-2, 2, size=m.nv)
        mujoco.mj_forward(m, d)
        variant.apply(m, d)
        expected = np.asarray(planner_force(d.qpos, d.qvel)).ravel()
        assert np.allclose(variant.last_force[0], expected, rtol=0, atol=1e-9), (variant.last_force[0], expected)
    c = soft.dissipation
    assert dissipation_factor(0.0, c) == 1.0
    assert dissipation_factor(-1.0, c) == pytest.approx(1 + c, rel=3e-3)
    assert dissipation_factor(2.0 / c, c) < 0.06
