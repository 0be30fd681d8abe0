"""The plan audit (trajopt.audit): the interpolant between the nodes, judged physically."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trajopt.audit import THRESHOLDS, audit
from trajopt.contact.base import NoContact
from trajopt.model import RobotModel
from trajopt.problem import Problem
from trajopt.solve import solve
from trajopt.trajectory import Trajectory, TrajectoryError

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def robot():
    return RobotModel("planar_hopper")


@pytest.fixture(scope="module")
def free_fall(robot):
    """0.1 s of free fall from 0.3 m (no contact model): a Hermite-Simpson plan in the air."""
    problem = Problem.for_task(robot, contact="soft", nodes=11, duration=0.1, end_at_rest=False)
    problem.contact = NoContact(robot)
    result = solve(problem, scheme="hermite_simpson")
    assert result.converged
    traj = result.trajectory
    assert traj.contact_force_mid is not None and traj.contact_force_mid.shape == (10, 1, 3)
    return traj


def _with(traj, **arrays):
    keys = ("t", "q", "v", "a", "u", "contact_force", "qfrc_external", "u_mid", "contact_force_mid")
    values = {k: getattr(traj, k) for k in keys}
    values.update(arrays)
    return Trajectory(**values, meta=dict(traj.meta, contact="hard_noslip"))


def test_free_fall_passes_and_momentum_is_gravity_alone(free_fall, robot):
    result = audit(free_fall, robot=robot)
    assert result["passed"], result["failed_checks"]
    assert len(result["flight_phases"]) == 1
    phase = result["flight_phases"][0]
    assert phase["t_end_s"] - phase["t_start_s"] == pytest.approx(0.1)
    # m Δv_com = m g Δt up to the scheme's own error (the CoM is nonlinear in q; measured
    # 3.6e-4 m/s with the legs swinging, 10 intervals): nothing but gravity acts in the air
    assert phase["unexplained_dv_mps"] <= 1e-3
    g_impulse = np.asarray(phase["gravity_impulse_Ns"])
    assert g_impulse[2] == pytest.approx(-9.81 * 6.8 * 0.1, rel=1e-3)
    assert np.allclose(phase["momentum_change_Ns"], g_impulse, atol=6.8e-3)
    assert result["min_clearance_m"] > 0.1 and result["off_ground_force_N"] == 0.0


def test_a_midpoint_impulse_in_the_air_is_found(free_fall, robot):
    """A force at one collocation midpoint with the foot high above the ground (the impulse
    hidden between two force-free nodes): the audit sees it at the midpoint, in N."""
    Fm = np.zeros_like(free_fall.contact_force_mid)
    Fm[4, 0, 2] = 300.0
    result = audit(_with(free_fall, contact_force_mid=Fm), robot=robot)
    assert result["off_ground_force_N"] == pytest.approx(300.0)
    assert result["off_ground_force_t_s"] == pytest.approx(0.045)
    assert not result["checks"]["off_ground_force"]["passed"]
    # complementarity at the midpoint: gap × force / W, in m, far above its limit
    assert result["complementarity_violation_m"]["midpoints"] > 0.1 * 300 / robot.weight
    assert result["complementarity_violation_m"]["nodes"] == 0.0


def test_penetration_between_the_nodes_is_measured(free_fall, robot):
    """Lower the whole plan so that the lowest node puts the foot 2 cm below the ground: the
    fine grid finds at least those 2 cm (the interpolant may dip a little further between
    nodes), and the plan fails the 1 cm limit."""
    q = free_fall.q.copy()
    drop = min(robot.foot_heights(qk)[0] for qk in q) + 0.02
    q[:, 1] -= drop
    result = audit(_with(free_fall, q=q), robot=robot)
    t = np.linspace(0.0, 0.1, 4001)  # brute force: 400 samples per interval
    deepest = -min(robot.foot_heights(qk)[0] for qk in _with(free_fall, q=q).sample(t)[0])
    assert deepest >= 0.02
    assert result["max_penetration_m"] == pytest.approx(deepest, abs=1e-4)
    assert THRESHOLDS["max_penetration_m"] < 0.02 and not result["checks"]["penetration"]["passed"]


def test_midpoint_forces_round_trip_and_are_checked(free_fall, tmp_path):
    back = Trajectory.load(free_fall.save(tmp_path / "plan.npz"))
    assert np.array_equal(back.contact_force_mid, free_fall.contact_force_mid)
    with pytest.raises(TrajectoryError, match="contact_force_mid must have shape"):
        _with(free_fall, contact_force_mid=np.zeros((3, 1, 3)))
    bad = free_fall.contact_force_mid.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(TrajectoryError, match="contact_force_mid contains NaN"):
        _with(free_fall, contact_force_mid=bad)


def test_audit_command_line(free_fall, tmp_path):
    path = free_fall.save(tmp_path / "plan.npz")
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}
    ok = subprocess.run([sys.executable, "-m", "trajopt", "audit", str(path), "--json"], capture_output=True,
                        text=True, timeout=120, env=env)
    assert ok.returncode == 0, ok.stderr
    result = json.loads(ok.stdout.strip().splitlines()[-1])
    assert result["passed"] is True and set(result["checks"]) >= {"penetration", "off_ground_force", "flight_momentum"}
    bad = subprocess.run([sys.executable, "-m", "trajopt", "audit", str(tmp_path / "missing.npz")],
                         capture_output=True, text=True, timeout=120, env=env)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "does not exist" in bad.stderr


def test_solve_reports_its_audit(tmp_path):
    """``solve --json`` carries the audit of the plan it wrote; a failed audit is a warning
    line on stderr, not a failed solve (``success`` is converged + goal, exit 0)."""
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}
    proc = subprocess.run([sys.executable, "-m", "trajopt", "solve", "--robot", "planar_hopper", "--out",
                           str(tmp_path / "p.npz"), "--json"], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr[-800:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["success"] is True and out["plan"]
    assert out["audit_passed"] is out["audit"]["passed"] is (not out["audit"]["failed_checks"])
    warned = [line for line in proc.stderr.splitlines() if line.startswith("warning: the plan")]
    assert len(warned) == (0 if out["audit_passed"] else 1)
    again = audit(Trajectory.load(out["plan"]))
    assert again["checks"] == out["audit"]["checks"]  # the file's audit is the one reported
