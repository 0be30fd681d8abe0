"""Menagerie-style model tests: every scene compiles, follows the house conventions and steps
under random controls (within the control ranges) with zero MuJoCo warnings, for every
simulator contact variant."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

import assets
from assets.tasks import get_task
from envs.contact_variants import SIM_CONTACTS, foot_geom_ids, foot_site_ids, make_contact

ROBOTS = list(assets.ROBOTS)
FOOT_SITES = {"planar_hopper": ["foot"], "hopper3d": ["foot"], "biped": ["left_foot", "right_foot"]}


def _load(robot):
    return mujoco.MjModel.from_xml_path(str(assets.mjcf_path(robot)))


def _warnings(data) -> int:
    return int(sum(data.warning[i].number for i in range(len(data.warning))))


@pytest.mark.parametrize("robot", ROBOTS)
def test_scene_compiles_with_house_conventions(robot):
    m = _load(robot)
    assert assets.mjcf_path(robot).is_absolute()
    assert m.nq == m.nv, "no free/ball joints: qpos and qvel share coordinates"
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert 0.001 <= m.opt.timestep <= 0.002
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "track") >= 0
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert floor >= 0 and m.geom_type[floor] == mujoco.mjtGeom.mjGEOM_PLANE
    assert np.allclose(m.geom_pos[floor], 0.0)
    assert [m.site(i).name for i in foot_site_ids(m)] == FOOT_SITES[robot]
    # every actuated joint has armature and damping; every actuator a control range
    for a in range(m.nu):
        dof = m.jnt_dofadr[m.actuator_trnid[a, 0]]
        assert m.dof_armature[dof] > 0 and m.dof_damping[dof] > 0
        assert m.actuator_ctrllimited[a]
    # point feet: small spheres, friction 0.8, centred on their sites
    for g, s in zip(foot_geom_ids(m), foot_site_ids(m)):
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert m.geom_size[g, 0] == pytest.approx(0.02)
        assert m.geom_friction[g, 0] == pytest.approx(0.8)
        assert m.geom_bodyid[g] == m.site_bodyid[s]
        assert np.allclose(m.geom_pos[g], m.site_pos[s])
    # the task's state vector matches the model
    assert get_task(robot).nq == m.nq


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("start", ["home", "task"])
def test_start_states_float_above_ground(robot, start):
    m = _load(robot)
    d = mujoco.MjData(m)
    if start == "home":
        mujoco.mj_resetDataKeyframe(m, d, 0)
    else:
        d.qpos[:], d.qvel[:] = get_task(robot).initial_state()
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    clearance = d.site_xpos[foot_site_ids(m), 2] - 0.02
    assert np.all(clearance > 0.05), clearance
    if start == "task":
        assert clearance == pytest.approx(get_task(robot).default_height, abs=1e-9)


@pytest.mark.parametrize("robot", ROBOTS)
def test_series_spring_is_a_position_actuator(robot):
    """Hoppers: the leg force is k_l (u − r) with k_l = 3000 N/m (position actuator kp)."""
    m = _load(robot)
    a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "leg")
    if robot == "biped":
        assert a < 0
        return
    d = mujoco.MjData(m)
    j = m.actuator_trnid[a, 0]
    d.qpos[m.jnt_qposadr[j]] = 0.02
    d.ctrl[a] = 0.1
    mujoco.mj_forward(m, d)
    assert d.actuator_force[a] == pytest.approx(3000.0 * (0.1 - 0.02), rel=1e-12)


@pytest.mark.parametrize("sim_contact", list(SIM_CONTACTS))
@pytest.mark.parametrize("robot", ROBOTS)
def test_one_second_of_random_controls_without_warnings(robot, sim_contact):
    """1 s from the task's start under controls drawn uniformly in ctrlrange every 10 ms,
    through the environment's own stepping (so the external-force variants are included)."""
    import gymnasium as gym

    import envs

    env = gym.make(envs.ENV_IDS[robot], sim_contact=sim_contact, terminate_when_fallen=False,
                   disable_env_checker=True).unwrapped
    for seed in (0, 1):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        lo, hi = env.model.actuator_ctrlrange.T
        steps = int(round(1.0 / env.dt))
        for _ in range(steps):
            env.step(rng.uniform(lo, hi))
        assert env.data.time == pytest.approx(1.0)
        assert _warnings(env.data) == 0, [(i, env.data.warning[i].number) for i in range(8)]
        assert np.all(np.isfinite(env.data.qpos)) and np.all(np.isfinite(env.data.qvel))
    env.close()


def test_contact_variants_change_what_they_say():
    m0 = _load("planar_hopper")
    feet = foot_geom_ids(m0)
    floor = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    for name, tc in (("mujoco_stiff", 0.005), ("mujoco_soft", 0.05)):
        m = _load("planar_hopper")
        make_contact(name, m)
        assert np.allclose(m.geom_solref[[floor, *feet]], [tc, 1.0])
    m = _load("planar_hopper")
    make_contact("mujoco_elliptic", m)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    for name in ("smooth", "spring_damper"):
        m = _load("planar_hopper")
        v = make_contact(name, m)
        assert v.external and np.all(m.geom_contype[feet] == 0) and np.all(m.geom_conaffinity[feet] == 0)
        leg = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "leg")
        assert bool(m.jnt_limited[leg]) == (name == "spring_damper")
    with pytest.raises(ValueError, match="allowed: mujoco, mujoco_stiff"):
        make_contact("bullet", _load("biped"))


def test_readme_numbers_are_those_of_the_compiled_models():
    """assets/mjcf/README.md's generated tables equal what the compiled MjModels say."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    run = subprocess.run([sys.executable, str(root / "scripts" / "mjcf_tables.py"), "--check"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
