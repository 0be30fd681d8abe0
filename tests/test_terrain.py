"""Terrain in the planner and the simulators (issue: harder tasks, terrain): the ground of a task
scene (floor plus boxes, ``assets.terrain``) is the same for MuJoCo, the planner's contact
models, the external-force variants and the metrics."""
from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest

import assets
from assets.tasks import get_task
from assets.terrain import SMOOTHING_M, Terrain, TerrainError
from envs.contact_variants import foot_geom_ids

STEP = "terrain/scene_step.xml"


@pytest.fixture(scope="module")
def step_model():
    return mujoco.MjModel.from_xml_path(str(assets.mjcf_path("planar_hopper", STEP)))


def test_terrain_distance_equals_mujocos_geom_distance(step_model):
    """The twin test: at 2000 random foot-sphere positions around the step (in the air, on and
    inside the ground, at its edges) the terrain's smooth distance minus the radius equals
    MuJoCo's ``mj_geomDistance`` to the floor and the box: within 1e-6 m where one surface is
    clearly the nearest, and within the smoothing's ρ·ln 2 (3.5 mm) at the inner corner where
    the floor and the step's face are equally near."""
    m = step_model
    d = mujoco.MjData(m)
    terrain = Terrain.from_model(m)
    assert [b.name for b in terrain.boxes] == ["step"] and terrain.boxes[0].top == pytest.approx(0.1)
    foot = int(foot_geom_ids(m)[0])
    r = float(m.geom_size[foot, 0])
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "step")
    rng = np.random.default_rng(7)
    ln2 = SMOOTHING_M * np.log(2)
    clear = corner = 0
    mujoco.mj_kinematics(m, d)  # the floor's and the box's global poses (static)
    fromto = np.zeros(6)
    for _ in range(2000):
        p = np.array([rng.uniform(0.3, 1.9), 0.0, rng.uniform(-0.01, 0.25)])
        if rng.random() < 0.3:  # near the step's edges
            p[0] = rng.choice([0.6, 1.6]) + rng.uniform(-0.03, 0.03)
            p[2] = rng.uniform(0.0, 0.15)
        d.geom_xpos[foot] = p  # mj_geomDistance reads the geoms' global poses: the foot placed at p
        d.geom_xmat[foot] = np.eye(3).ravel()
        ours = terrain.distance(p) - r
        d_floor = mujoco.mj_geomDistance(m, d, foot, floor, 1.0, fromto)
        d_box = mujoco.mj_geomDistance(m, d, foot, box, 1.0, fromto)
        theirs = min(d_floor, d_box)
        if theirs < -1e-6 and max(d_floor, d_box) < 0.5 * SMOOTHING_M:
            continue  # inside both (below the floor under the box): no single distance to compare
        if abs(d_floor - d_box) > 10 * SMOOTHING_M:  # the union's error ρ·e^(−10) ≈ 2e-7 m
            assert ours == pytest.approx(theirs, abs=1e-6), (p, ours, d_floor, d_box)
            clear += 1
        else:
            assert theirs - ln2 - 1e-6 <= ours <= theirs + 1e-6, (p, ours, d_floor, d_box)
            corner += 1
    assert clear > 800 and corner > 200, (clear, corner)


def test_planner_distance_and_normal_match_the_numeric_terrain(step_model):
    """The CasADi expression of the distance is the NumPy one (1e-12 m), and its normalised
    gradient is the numeric normal: up on the floor and on the step's top, −x on the step's near
    face, between the two at the top edge."""
    terrain = Terrain.from_model(step_model)
    p = ca.SX.sym("p", 3)
    dist = ca.Function("d", [p], [terrain.distance(p, ca), ca.gradient(terrain.distance(p, ca), p)])
    rng = np.random.default_rng(1)
    for _ in range(200):
        x = np.array([rng.uniform(0, 2), 0, rng.uniform(-0.02, 0.3)])
        dv, g = dist(x)
        assert float(dv) == pytest.approx(terrain.distance(x), abs=1e-12)
        n = np.asarray(g).ravel() / np.linalg.norm(np.asarray(g))
        assert np.allclose(n, terrain.normal(x), atol=1e-5), (x, n, terrain.normal(x))
    assert np.allclose(terrain.normal([0.2, 0, 0.05]), [0, 0, 1])
    assert np.allclose(terrain.normal([1.0, 0, 0.15]), [0, 0, 1])
    assert np.allclose(terrain.normal([0.58, 0, 0.07]), [-1, 0, 0], atol=1e-4)
    n_edge = terrain.normal([0.58, 0, 0.12])
    assert n_edge[0] < -0.3 and n_edge[2] > 0.3
    assert terrain.height(1.0) == pytest.approx(0.1) and terrain.height(0.5) == 0.0
    assert terrain.height(0.55, margin=0.1) == pytest.approx(0.1)


def test_flat_scenes_keep_their_hash_and_unsupported_terrain_is_refused(step_model):
    """A terrain scene lives in a subfolder: the flat scene's MJCF hash (in every plan file)
    does not change; the step scene has its own. Rotated boxes and other geoms are refused."""
    flat = assets.mjcf_sha256("planar_hopper")
    assert assets.mjcf_sha256("planar_hopper", STEP) != flat
    assert Terrain.from_model(mujoco.MjModel.from_xml_path(str(assets.mjcf_path("planar_hopper")))).flat
    spec = mujoco.MjSpec.from_file(str(assets.mjcf_path("planar_hopper", STEP)))
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1], pos=[3, 0, 0.1],
                            quat=[0.9238795, 0, 0, 0.3826834])
    with pytest.raises(TerrainError, match="rotated"):
        Terrain.from_model(spec.compile())
    with pytest.raises(ValueError, match="no scene"):
        assets.mjcf_path("planar_hopper", "../biped/scene.xml")


def test_external_variant_pushes_off_the_steps_face_and_holds_on_its_top(step_model):
    """``smooth`` in the step scene: a foot pressed 1 cm into the step's near face is pushed
    back along −x, a foot 1 cm into its top is pushed up with the planar hopper's softplus law —
    the same force as the planner's soft model there (1e-9 N)."""
    from envs.contact_variants import make_contact
    from trajopt.contact import get_contact_model
    from trajopt.model import RobotModel

    m = mujoco.MjModel.from_xml_path(str(assets.mjcf_path("planar_hopper", STEP)))
    variant = make_contact("smooth", m)
    d = mujoco.MjData(m)
    robot = RobotModel("planar_hopper", scene=STEP)
    soft = get_contact_model("soft", robot)
    q, v = ca.SX.sym("q", robot.nq), ca.SX.sym("v", robot.nv)
    planner = ca.Function("F", [q, v], [soft.forces(q, v, ca.SX.zeros(0))])
    task = get_task("planar_hopper", "step_up")
    r = 0.02
    for foot_xz, direction in (((0.6 - r + 0.01, 0.05), 0), ((1.0, 0.1 + r - 0.01), 2)):
        qpos = np.array(task.q_stand)
        qpos[0] = foot_xz[0]
        qpos[1] = foot_xz[1] + 0.5  # the foot sphere's centre is 0.5 m below the hip
        d.qpos[:] = qpos
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        variant.apply(m, d)
        f = variant.last_force[0]
        assert (f[0] < -10 and abs(f[2]) < 0.01 * abs(f[0])) if direction == 0 else (f[2] > 10 and abs(f[0]) < 0.01 * f[2]), f
        assert np.allclose(f, np.asarray(planner(d.qpos, d.qvel)).ravel(), atol=1e-9)
