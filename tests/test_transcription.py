"""Direct transcription: order of accuracy, LQR vs Riccati, the soft hop, the
report's flight-phase check, and the Trajectory file."""
from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from trajopt.contact.base import NoContact
from trajopt.model import RobotModel
from trajopt.problem import Problem
from trajopt.solve import solve
from trajopt.trajectory import Trajectory, TrajectoryError

OMEGA = 1.0  # rad/s of the test oscillator (ωh ≤ 0.2: the asymptotic regime of every scheme)
OSCILLATOR = f"""
<mujoco model="oscillator">
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="mass">
      <joint name="x" type="slide" axis="1 0 0" stiffness="{OMEGA ** 2}"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
    </body>
  </worldbody>
</mujoco>
"""
DOUBLE_INTEGRATOR = """
<mujoco model="double_integrator">
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="cart">
      <joint name="x" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="2" diaginertia="1 1 1"/>
    </body>
  </worldbody>
  <actuator><motor name="f" joint="x" gear="1"/></actuator>
</mujoco>
"""


def _model(tmp_path, xml, name):
    path = tmp_path / f"{name}.xml"
    path.write_text(xml)
    return RobotModel(path)


def _plain_problem(robot, x0, duration, nodes, Q=None, H=None, R=None):
    nx, nu = robot.nx, robot.nu
    return Problem(robot=robot, contact=NoContact(robot), x0=np.asarray(x0, float), x_goal=np.zeros(nx),
                   duration=duration, nodes=nodes, Q=np.zeros(nx) if Q is None else Q,
                   H=np.zeros(nx) if H is None else H, R=np.zeros(nu) if R is None else R,
                   R_rate=np.zeros(nu))


@pytest.mark.parametrize("scheme, order", [("forward_euler", 1), ("backward_euler", 1),
                                           ("trapezoidal", 2), ("hermite_simpson", 4)])
def test_order_of_accuracy(tmp_path, scheme, order):
    """Global error at t_f of the solved NLP on x'' = -ω² x, x(0) = 1: slope within ±0.3."""
    robot = _model(tmp_path, OSCILLATOR, "osc")
    T = 2.0
    errors, hs = [], []
    for N in (10, 20, 40, 80):
        res = solve(_plain_problem(robot, [1.0, 0.0], T, N + 1), scheme=scheme)
        assert res.success, res.status
        exact = np.array([math.cos(OMEGA * T), -OMEGA * math.sin(OMEGA * T)])
        final = np.array([res.trajectory.q[-1, 0], res.trajectory.v[-1, 0]])
        errors.append(np.linalg.norm(final - exact))
        hs.append(T / N)
    slope = np.polyfit(np.log(hs), np.log(errors), 1)[0]
    print(f"{scheme}: errors {['%.2e' % e for e in errors]}, slope {slope:.2f}")
    assert min(errors) > 1e-13  # still above round-off: the slope measures the scheme
    assert abs(slope - order) <= 0.3, (scheme, slope, errors)


def test_linear_quadratic_problem_matches_riccati(tmp_path):
    """Min ∫ xᵀQx + R u² dt + x_Nᵀ H x_N for m x'' = u: the NLP's cost and u(0) equal the
    continuous-time finite-horizon Riccati solution."""
    from scipy.integrate import solve_ivp

    robot = _model(tmp_path, DOUBLE_INTEGRATOR, "di")
    mass = 2.0
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0 / mass]])
    Q, H, R, T = np.diag([3.0, 0.5]), np.diag([10.0, 1.0]), np.array([[0.2]]), 2.0
    x0 = np.array([1.0, -0.5])

    def riccati(t, p):
        P = p.reshape(2, 2)
        return -(A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T) @ P + Q).ravel()

    P0 = solve_ivp(riccati, (T, 0.0), H.ravel(), rtol=1e-12, atol=1e-12).y[:, -1].reshape(2, 2)
    res = solve(_plain_problem(robot, x0, T, 101, Q=np.diag(Q), H=np.diag(H), R=np.diag(R)), scheme="hermite_simpson")
    assert res.success
    assert res.cost == pytest.approx(x0 @ P0 @ x0, rel=1e-5)
    u0 = -(np.linalg.solve(R, B.T) @ P0 @ x0)[0]
    assert res.trajectory.u[0, 0] == pytest.approx(u0, rel=1e-3)


@pytest.fixture(scope="module")
def soft_hop():
    return solve(Problem.for_task("planar_hopper", contact="soft"), scheme="hermite_simpson")


def test_soft_hop_reaches_goal_at_rest(soft_hop):
    assert soft_hop.success, soft_hop.status
    traj = soft_hop.trajectory
    assert abs(traj.q[-1, 0] - 1.0) <= 0.02
    assert np.max(np.abs(traj.v[-1, :3])) <= 0.05  # base at rest
    assert RobotModel("planar_hopper").foot_heights(traj.q[-1])[0] <= 0.005  # standing on the ground


def test_rest_continuation_is_a_warm_stage_of_the_same_nlp(soft_hop):
    """The task's rest constraint (a_N = 0) comes as one more stage after the free-end solve,
    restarted from its primal-dual point: the last node is a static equilibrium, and the stage is
    cheap (measured 8 iterations on the planar hop; a cold IPOPT restart from the primal point
    alone took 33, and 448 on the 3D hopper's hop_around)."""
    stages = soft_hop.stages
    assert [st.get("end") for st in stages] == ["free", None]
    assert all(st["success"] for st in stages)
    assert stages[1]["iterations"] <= 20
    assert np.max(np.abs(soft_hop.trajectory.a[-1])) <= 1e-9
    assert soft_hop.trajectory.meta["end_at_rest"] is True


def test_plan_invariant_holds_in_mujoco(soft_hop):
    """M a + qfrc_bias − qfrc_passive = qfrc_actuator + qfrc_external at every node, with
    MuJoCo's own terms (contacts and limits off), to IPOPT's acceptable constraint violation
    (1e-7 on rows scaled by the robot's weight: 6.7e-6 N; measured 2.6e-6 N with the damped
    soft contact, 1e-6 N before). A model mismatch would show at 1e-3 N and more."""
    traj = soft_hop.trajectory
    robot = RobotModel("planar_hopper")
    m = robot.mj
    d = mujoco.MjData(m)
    M = np.zeros((m.nv, m.nv))
    worst = 0.0
    for k in range(traj.N):
        d.qpos[:], d.qvel[:], d.ctrl[:] = traj.q[k], traj.v[k], traj.u[k]
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        lhs = M @ traj.a[k] + d.qfrc_bias - d.qfrc_passive
        worst = max(worst, np.max(np.abs(lhs - d.qfrc_actuator - traj.qfrc_external[k])))
    assert worst <= 1e-7 * robot.weight, worst


def test_flight_phase_com_stays_put_under_hermite_simpson(soft_hop):
    """The report's physical-consistency check: nothing but gravity acts before the first
    touch-down, so the CoM's horizontal path stays on its start state's ballistic line. Measured
    on the interpolant up to the first interpolated force above 1 N (trajopt.audit.first_flight_drift):
    0.61 mm (backward Euler 1.7 mm; 0.26 mm with ``midpoint_rate=True``, which stops the
    midpoint controls chattering ±20 N m against their nodes). The 1.1-1.2 mm of the older check
    came from counting the flight up to the first *node* force above 1 N: it ran past a contact
    at a midpoint."""
    from trajopt.audit import first_flight_drift

    drift, end = first_flight_drift(soft_hop.trajectory)
    assert end >= 0.15  # there is a flight phase before the first touch-down
    assert drift <= 1e-3, drift


def test_sample_interpolates_between_nodes(soft_hop):
    traj = soft_hop.trajectory
    q, v, u = traj.sample(traj.t)
    assert np.allclose(q, traj.q) and np.allclose(v, traj.v) and np.allclose(u, traj.u)
    mid = (traj.t[:-1] + traj.t[1:]) / 2
    _, _, u_mid = traj.sample(mid)
    assert np.allclose(u_mid, traj.u_mid)  # Hermite-Simpson: the quadratic passes through u_c


def test_trajectory_round_trip_and_bad_files(soft_hop, tmp_path):
    traj = soft_hop.trajectory
    path = traj.save(tmp_path / "plan.npz")
    back = Trajectory.load(path)
    for key in ("t", "q", "v", "a", "u", "contact_force", "qfrc_external", "u_mid"):
        assert np.array_equal(getattr(back, key), getattr(traj, key))
    assert back.meta == json.loads(json.dumps(traj.meta))
    assert not list(tmp_path.glob(".tmp-*"))  # atomic write leaves no temporary file

    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[: 2000])
    with pytest.raises(TrajectoryError, match="corrupt or truncated"):
        Trajectory.load(truncated)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(TrajectoryError, match="not a trajectory"):
        Trajectory.load(foreign)
    changed = dict(traj.meta, mjcf_sha256="0" * 64)
    Trajectory(**{k: getattr(traj, k) for k in ("t", "q", "v", "a", "u", "contact_force", "qfrc_external")},
               meta=changed).save(tmp_path / "old.npz")
    with pytest.raises(TrajectoryError, match="different MJCF"):
        Trajectory.load(tmp_path / "old.npz")
    with pytest.raises(TrajectoryError, match="does not exist"):
        Trajectory.load(tmp_path / "missing.npz")


def test_same_problem_gives_bit_identical_plans(soft_hop):
    """Determinism: the same command twice produces the same plan, bit for bit."""
    again = solve(Problem.for_task("planar_hopper", contact="soft"), scheme="hermite_simpson").trajectory
    for key in ("t", "q", "v", "a", "u", "contact_force", "qfrc_external", "u_mid"):
        assert np.array_equal(getattr(again, key), getattr(soft_hop.trajectory, key)), key
