"""The walk's stepping initial guess (trajopt.gait_guess): its poses put the feet where it says,
in MuJoCo's kinematics, and its feet step alternately while the other stands still."""
from __future__ import annotations

import numpy as np
import pytest

from trajopt.problem import Problem
from validate.metrics import kinematics


@pytest.fixture(scope="module")
def walk():
    problem = Problem.for_task("biped", "walk")
    problem.guess_state(problem.duration / 2)  # builds the guess after the ballistic landing
    return problem, problem._walk_guess


def _feet(problem, ts):
    X = np.array([problem.guess_state(t) for t in ts])
    nv = problem.robot.nv
    feet, gaps, _, _ = kinematics("biped", None).evaluate(X[:, :nv], X[:, nv:])
    return X, feet, gaps


def test_the_guessed_poses_put_the_feet_on_their_targets(walk):
    """Inverse kinematics against MuJoCo's forward kinematics (foot sites), wherever the target is
    within the clipped reach."""
    problem, guess = walk
    ts = np.linspace(guess.t0 + 1e-3, guess.t1 - 1e-3, 200)
    _, feet, _ = _feet(problem, ts)
    targets = np.array([guess._feet(t) for t in ts])  # (T, 2, (x, z))
    assert np.max(np.abs(feet[:, :, [0, 2]] - targets)) < 1e-9


def test_the_guess_steps_alternately_and_plants_the_stance_foot(walk):
    problem, guess = walk
    dt = 2e-3
    ts = np.arange(guess.t0, guess.t1, dt)
    X, feet, gaps = _feet(problem, ts)
    lifted = gaps > 1e-9  # a stance foot's sphere sits exactly on the floor
    # a planted foot does not move; a foot moves only while lifted (and touches down to land)
    moving = np.abs(np.diff(feet[:, :, 0], axis=0)) > 1e-9
    assert not np.any(moving & ~lifted[:-1] & ~lifted[1:])
    assert not np.any(lifted.all(axis=1)), "the guess has no flight phase: one foot always stands"
    swings = []
    for f in (0, 1):
        rises = np.flatnonzero(np.diff(lifted[:, f].astype(int)) == 1)
        swings += [(ts[k], "LR"[f]) for k in rises]
    steps = "".join(foot for _, foot in sorted(swings))
    assert len(steps) >= 6 and all(a != b for a, b in zip(steps, steps[1:])), steps
    assert steps[0] == "L"  # the rear foot of the standing pose steps first
    assert problem.guess_state(problem.duration)[0] == pytest.approx(3.0)
    assert np.all(np.isfinite(X)) and np.max(np.abs(X[:, problem.robot.nv:])) < 10.0  # rad/s, m/s


def test_a_task_without_the_guess_keeps_the_gliding_guess():
    """The report's step keeps its guess (its plans are unchanged): the walk's guess is opt-in per
    task (``Task.guess``)."""
    problem = Problem.for_task("biped")
    assert "guess" not in problem.meta
    nv = problem.robot.nv
    x = problem.guess_state(problem.duration / 2)  # gliding: the joints in the standing pose
    assert np.allclose(x[3:nv], problem.x_goal[3:nv]) and not hasattr(problem, "_walk_guess")
