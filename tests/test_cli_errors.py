"""Bad input to the planner's command line: one clear line on stderr, exit code 2, no
traceback, nothing written."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """A real (short, cheap) plan of each of two robots, and broken files derived from one."""
    from trajopt.contact.base import NoContact
    from trajopt.problem import Problem
    from trajopt.solve import solve

    folder = tmp_path_factory.mktemp("plans")
    out = {}
    for robot in ("planar_hopper", "biped"):
        problem = Problem.for_task(robot, contact="soft", nodes=6, duration=0.1, end_at_rest=False)
        problem.contact = NoContact(problem.robot)  # free fall: a trivially solvable plan
        result = solve(problem, scheme="trapezoidal")
        assert result.converged  # free fall: converged, far from the goal, a valid plan file
        out[robot] = result.trajectory.save(folder / f"{robot}.npz")
    good = out["planar_hopper"].read_bytes()
    (folder / "truncated.npz").write_bytes(good[: len(good) // 3])
    np.savez(folder / "foreign.npz", x=np.zeros(4))
    from trajopt.trajectory import Trajectory
    t = Trajectory.load(out["planar_hopper"])
    t.meta["mjcf_sha256"] = "f" * 64
    t.save(folder / "stale.npz")
    (folder / "a_file").write_text("not a folder")
    return folder


def _run(args, cwd):
    return subprocess.run([sys.executable, "-m", "trajopt", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})


SOLVE = ["solve", "--robot", "planar_hopper"]
CASES = {
    "unknown robot": (["solve", "--robot", "quadruped"], "invalid choice"),
    "unknown task": (SOLVE + ["--task", "backflip"], "unknown task"),
    "unknown contact": (SOLVE + ["--contact", "sticky"], "invalid choice"),
    "unknown scheme": (SOLVE + ["--scheme", "rk4"], "invalid choice"),
    "unknown solver": (SOLVE + ["--solver", "snopt"], "invalid choice"),
    "zero nodes": (SOLVE + ["--nodes", "0"], "integer in [2, 600]"),
    "non-integer nodes": (SOLVE + ["--nodes", "5.5"], "not an integer"),
    "zero duration": (SOLVE + ["--duration", "0"], "must be in [0.05, 10] s"),
    "negative duration": (SOLVE + ["--duration", "-1"], "must be in [0.05, 10] s"),
    "NaN goal": (SOLVE + ["--goal-x", "nan"], "not a finite number"),
    "infinite goal": (SOLVE + ["--goal-x", "inf"], "not a finite number"),
    "goal out of reach": (SOLVE + ["--goal-x", "25"], "out of reach"),
    "goal-y on a planar robot": (SOLVE + ["--goal-y", "0.5"], "planar"),
    "negative start height": (SOLVE + ["--initial-height", "-0.2"], "initial height"),
    "out not .npz": (SOLVE + ["--out", "plan.txt"], "must end in .npz"),
    "out under a file": (SOLVE + ["--out", "a_file/plan.npz"], "is not a folder"),
    "plot under a file": (SOLVE + ["--plot", "a_file/p.png"], "is not a folder"),
    "missing warm start": (SOLVE + ["--warm-start", "nope.npz"], "does not exist"),
    "truncated warm start": (SOLVE + ["--warm-start", "truncated.npz"], "corrupt or truncated"),
    "foreign warm start": (SOLVE + ["--warm-start", "foreign.npz"], "not a trajectory file"),
    "stale warm start": (SOLVE + ["--warm-start", "stale.npz"], "different MJCF"),
    "warm start of another robot": (SOLVE + ["--warm-start", "biped.npz"], "is for robot 'biped'"),
    "library not a folder": (SOLVE + ["--library", "a_file"], "--library: plan library 'a_file' is not a directory"),
    "library and warm start": (SOLVE + ["--library", ".", "--warm-start", "biped.npz"], "give one of them"),
    "contact schedule without a library": (SOLVE + ["--contact", "hard_coulomb", "--contact-schedule", "full"],
                                           "applies to a start from --library"),
    "unknown contact schedule": (SOLVE + ["--library", ".", "--contact-schedule", "often"], "invalid choice"),
    "fatrop on an implicit transcription": (SOLVE + ["--solver", "fatrop"], "does not apply"),
    "no command": ([], "a command is required"),
    "unknown command": (["fly"], "invalid choice"),
    "reproduce into a file": (["reproduce", "--out", "a_file"], "not a folder"),
    "stiffen a hard contact": (SOLVE + ["--contact", "hard_noslip", "--stiffen"], "for the soft contact"),
    "bound the depth of a hard contact": (SOLVE + ["--contact", "hard_coulomb", "--max-penetration", "0.005"], "for the soft contact"),
    "a negative depth bound": (SOLVE + ["--max-penetration", "-0.01"], "--max-penetration"),
    "audit a missing plan": (["audit", "nope.npz"], "does not exist"),
    "audit a truncated plan": (["audit", "truncated.npz"], "corrupt or truncated"),
    "audit a foreign file": (["audit", "foreign.npz"], "not a trajectory file"),
    "audit a stale plan": (["audit", "stale.npz"], "different MJCF"),
    "audit without a plan": (["audit"], "required"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_one_line_exit_2_nothing_written(plans, name):
    args, words = CASES[name]
    before = sorted(p.name for p in plans.rglob("*"))
    proc = _run(args, cwd=plans)
    after = sorted(p.name for p in plans.rglob("*"))
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-500:])
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    assert words in lines[0], lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    assert before == after, set(after) ^ set(before)
