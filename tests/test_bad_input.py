"""The command-line contract, case by case, for every command (``trajopt``, ``validate``,
``validate rl``, ``envs.demo``, ``benchmarks``) and the Python API behind it:

* bad input: exit code 2, one line on stderr starting with ``error:``, no traceback, and the
  output tree unchanged (no file, no run folder, no temporary left behind);
* a plan that converged but misses its goal: exit 1, ``"success": false``, no plan written;
* SIGINT during a solve: exit 130 (``KeyboardInterrupt`` from the API), nothing written.

Each case runs the real command in a fresh process, in a folder of its own.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
ENV = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
       "HOME": os.environ.get("HOME", "/root")}


def _plan_arrays(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _write_raw(path: Path, arrays: dict, meta) -> None:
    """An .npz written without the Trajectory checks (what a foreign or damaged tool may leave)."""
    np.savez(path, **{**arrays, "meta": np.array(json.dumps(meta))})


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A cheap real plan (free fall, converged) and damaged variants of it, plus a file where a
    folder is expected and an RL run folder without evaluations."""
    from trajopt.contact.base import NoContact
    from trajopt.problem import Problem
    from trajopt.solve import solve

    root = tmp_path_factory.mktemp("bad_input")
    problem = Problem.for_task("planar_hopper", contact="soft", nodes=6, duration=0.1, end_at_rest=False)
    problem.contact = NoContact(problem.robot)
    result = solve(problem, scheme="trapezoidal")
    assert result.converged
    good = result.trajectory.save(root / "plan.npz")
    arrays = _plan_arrays(good)
    meta = json.loads(str(arrays.pop("meta")))
    _write_raw(root / "meta_list.npz", arrays, [meta])
    _write_raw(root / "unknown_scheme.npz", arrays, {**meta, "scheme": "rk4"})
    _write_raw(root / "no_scheme.npz", arrays, {k: v for k, v in meta.items() if k != "scheme"})
    _write_raw(root / "unknown_contact.npz", arrays, {**meta, "contact": "velcro"})
    _write_raw(root / "long_t.npz", {**arrays, "t": arrays["t"] * 1e6}, meta)
    _write_raw(root / "unsorted_t.npz", {**arrays, "t": arrays["t"][::-1].copy()}, meta)
    q = arrays["q"].copy()
    q[2, 0] = np.nan
    _write_raw(root / "nan_q.npz", {**arrays, "q": q}, meta)
    _write_raw(root / "wrong_shape.npz", {**arrays, "u": arrays["u"][:, :1]}, meta)
    _write_raw(root / "unknown_robot.npz", arrays, {**meta, "robot": "quadruped"})
    (root / "a_file").write_text("not a folder")
    (root / "folder.npz").mkdir()
    run = root / "run_without_evals"
    run.mkdir()
    (run / "train.json").write_text(json.dumps({"robot": "planar_hopper", "algo": "ppo", "env": {}}))
    return root


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _run(module: str, args: list[str], cwd: Path, timeout: float = 300):
    return subprocess.run([sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=ENV)


SOLVE = ["solve", "--robot", "planar_hopper"]
RL_TRAIN = ["rl", "train", "--robot", "planar_hopper", "--algo", "ppo", "--timesteps", "64", "--n-envs", "1"]
# (module, arguments, words the one line must contain)
CASES = {
    # the cases of the issue
    "solve --out into a folder that cannot be made": ("trajopt", SOLVE + ["--out", "/proc/nope/o.npz"], "cannot write"),
    "solve --out on a read-only file system": ("trajopt", SOLVE + ["--out", "/proc/o.npz"], "cannot write"),
    "solve --plot on a read-only file system": ("trajopt", SOLVE + ["--plot", "/proc/p.png"], "cannot write"),
    "solve --duration below the limit": ("trajopt", SOLVE + ["--duration", "1e-6"], "[0.05, 10] s"),
    "solve --max-iter 0": ("trajopt", SOLVE + ["--max-iter", "0"], "integer in [1, 100000]"),
    "solve --nodes above the limit": ("trajopt", SOLVE + ["--nodes", "100000"], "integer in [2, 600]"),
    "reproduce --out unwritable": ("trajopt", ["reproduce", "--out", "/proc/nope"], "cannot write"),
    "envs.demo --out unwritable": ("envs.demo", ["--out", "/proc/nope"], "cannot write"),
    "rl train --out unwritable": ("validate", RL_TRAIN + ["--out", "/proc/nope"], "cannot write"),
    "rl train --set with a bad value": ("validate", RL_TRAIN + ["--set", "learning_rate=fast", "--out", "run"],
                                        "rejects these settings"),
    "rl train --init-from missing": ("validate", RL_TRAIN + ["--init-from", "missing.zip", "--out", "run"],
                                     "is not a model file"),
    "rl eval --out unwritable": ("validate", ["rl", "eval", "--controller", "zero", "--robot", "planar_hopper",
                                              "--out", "/proc/nope"], "cannot write"),
    "rl curves --out unwritable": ("validate", ["rl", "curves", "run_without_evals", "--out", "/proc/c.png"],
                                   "cannot write"),
    "rl compare --out unwritable": ("validate", ["rl", "compare", "--out", "/proc/nope/c"], "cannot write"),
    "replay a plan whose meta is a list": ("validate", ["replay", "meta_list.npz"], "meta"),
    "replay a plan of an unknown scheme": ("validate", ["replay", "unknown_scheme.npz"], "scheme 'rk4' is unknown"),
    "replay a plan without a scheme": ("validate", ["replay", "no_scheme.npz"], "scheme"),
    "replay a plan with t scaled by 1e6": ("validate", ["replay", "long_t.npz"], "at most 60 s"),
    # more of our own
    "solve --nodes 1": ("trajopt", SOLVE + ["--nodes", "1"], "integer in [2, 600]"),
    "solve --duration above the limit": ("trajopt", SOLVE + ["--duration", "11"], "[0.05, 10] s"),
    "solve --goal-x not a number": ("trajopt", SOLVE + ["--goal-x", "far"], "not a number"),
    "solve --max-iter not an integer": ("trajopt", SOLVE + ["--max-iter", "1e3"], "not an integer"),
    "solve --out is a folder": ("trajopt", SOLVE + ["--out", "folder.npz"], "is a folder, not a file"),
    "solve --plot not a png": ("trajopt", SOLVE + ["--plot", "p.pdf"], "must end in .png"),
    "solve --warm-start with a list meta": ("trajopt", SOLVE + ["--warm-start", "meta_list.npz"], "meta"),
    "replay an unknown contact model": ("validate", ["replay", "unknown_contact.npz"], "contact 'velcro' is unknown"),
    "replay unsorted node times": ("validate", ["replay", "unsorted_t.npz"], "strictly increasing"),
    "replay NaN in q": ("validate", ["replay", "nan_q.npz"], "NaN"),
    "replay wrong control shape": ("validate", ["replay", "wrong_shape.npz"], "do not match robot"),
    "replay an unknown robot": ("validate", ["replay", "unknown_robot.npz"], "quadruped"),
    "replay a missing plan": ("validate", ["replay", "nope.npz"], "does not exist"),
    "replay for another robot": ("validate", ["replay", "plan.npz", "--robot", "biped"], "not 'biped'"),
    "replay unknown controller": ("validate", ["replay", "plan.npz", "--controller", "telepathy"], "invalid choice"),
    "replay unknown sim contact": ("validate", ["replay", "plan.npz", "--sim-contact", "ice"], "invalid choice"),
    "replay --plot unwritable": ("validate", ["replay", "plan.npz", "--plot", "/proc/p.png"], "cannot write"),
    "replay --video not mp4": ("validate", ["replay", "plan.npz", "--video", "v.gif"], "must end in .mp4"),
    "replay --save-sim under a file": ("validate", ["replay", "plan.npz", "--save-sim", "a_file/s.npz"],
                                       "is not a folder"),
    "replay negative divergence threshold": ("validate", ["replay", "plan.npz", "--divergence-threshold", "-1"],
                                             "must be positive"),
    "study unknown task": ("validate", ["study", "--robot", "biped", "--task", "step_up", "--out", "new_study"],
                           "unknown task 'step_up' for biped"),
    "study --out is a file": ("validate", ["study", "--robot", "biped", "--out", "a_file"], "not a folder"),
    "study unknown controller": ("validate", ["study", "--robot", "biped", "--controllers", "pd,magic"],
                                 "unknown controller 'magic'"),
    "demo --out unwritable": ("validate", ["demo", "--out", "/proc/nope"], "cannot write"),
    "validate without a command": ("validate", [], "a command is required"),
    "rl train unknown robot": ("validate", ["rl", "train", "--robot", "quadruped", "--algo", "ppo"], "invalid choice"),
    "rl train unknown hyperparameter": ("validate", RL_TRAIN + ["--set", "warp_speed=9", "--out", "run"],
                                        "is not a ppo hyperparameter"),
    "rl eval missing run": ("validate", ["rl", "eval", "no_such_run"], "not an RL run folder"),
    "rl eval zero controller without robot": ("validate", ["rl", "eval", "--controller", "zero"], "needs --robot"),
    "rl curves of a run without evaluations": ("validate", ["rl", "curves", "run_without_evals", "--out", "c.png"],
                                               "has no evals.csv"),
    "envs.demo --steps 0": ("envs.demo", ["--steps", "0"], "integer in [1, 100000]"),
    "envs.demo --montage not png": ("envs.demo", ["--montage", "m.jpg"], "must end in .png"),
    "benchmarks --out unwritable": ("benchmarks", ["--out", "/proc/nope"], "cannot write"),
    "benchmarks unknown flag": ("benchmarks", ["--fast"], "unrecognized arguments"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_one_line_exit_2_nothing_written(folder, name):
    module, args, words = CASES[name]
    before = _tree(folder)
    proc = _run(module, args, cwd=folder)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-800:])
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    assert words in lines[0], lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    assert _tree(folder) == before, set(_tree(folder)) ^ set(before)


def test_a_converged_plan_that_misses_its_goal_is_a_failure(folder, tmp_path):
    """The start 1 m up with 0.3 s to hop 2 m and a free end (at rest it is infeasible): IPOPT
    converges, the plan ends far from the goal."""
    proc = _run("trajopt", SOLVE + ["--initial-height", "1", "--goal-x", "2", "--duration", "0.3", "--free-end",
                                    "--out", "p.npz", "--json"], cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr[-800:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["success"] is False and out["plan"] is None
    assert out["goal_error_m"] > 1.0
    assert isinstance(out["audit"], dict) and out["audit_passed"] is out["audit"]["passed"]  # audited all the same
    assert "from the goal" in out["failure"] and "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_sigint_inside_ipopt_raises_keyboard_interrupt():
    """CasADi reports a Ctrl-C inside IPOPT as the status NonIpopt_Exception_Thrown; the solve
    must not come back as a (failed) result but as the interrupt it was."""
    from trajopt.problem import Problem
    from trajopt.solve import solve

    problem = Problem.for_task("hopper3d", contact="soft")
    timer = threading.Timer(5.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    t0 = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            solve(problem, scheme="hermite_simpson")
    finally:
        timer.cancel()
    assert time.perf_counter() - t0 < 15.0  # the solve stopped at the interrupt (a full one takes ~20 s)


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def test_sigint_during_a_solve_exits_130_and_writes_nothing(tmp_path):
    """Ctrl-C while the solvers are still being built (1 s after "solving"; the 3D hop's build
    takes ~3 s), in a process that starts with SIGINT ignored, as a background job does (CI,
    nohup): the solve is interrupted all the same. Before, only the IPOPT calls were covered, and
    such a Ctrl-C was lost: the plan was solved and written."""
    proc = subprocess.Popen([sys.executable, "-m", "trajopt", "solve", "--robot", "hopper3d", "--out", "p.npz"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                            preexec_fn=_ignore_sigint)
    assert proc.stdout.readline().startswith("solving")  # the problem is being built and solved
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err[-800:]
    assert "interrupted: nothing written" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- Python API
def _plan(folder):
    from trajopt.trajectory import Trajectory

    return Trajectory.load(folder / "plan.npz")


API_CASES = {
    "env with an unknown sim contact": (lambda f: _make("PlanarHopper-v0", sim_contact="ice"), ValueError,
                                        "unknown sim_contact"),
    "env step with a NaN action": (lambda f: _stepped("PlanarHopper-v0", [np.nan, 0.0]), ValueError, "NaN"),
    "env step with a wrong action shape": (lambda f: _stepped("PointFootBiped-v0", [0.0]), ValueError, "shape"),
    "env set_state with infinite qvel": (lambda f: _set_state_inf(), ValueError, "finite"),
    "problem with a horizon of an hour": (lambda f: _problem(duration=3600.0), ValueError, "duration"),
    "problem with 10^5 nodes": (lambda f: _problem(nodes=100_000), ValueError, "nodes"),
    "problem with a goal out of reach": (lambda f: _problem(goal=[25.0]), ValueError, "out of reach"),
    "trajectory with a list meta": (lambda f: _with_meta(f, ["x"]), "TrajectoryError", "meta must be"),
    "trajectory with an unknown scheme": (lambda f: _with_meta(f, {"scheme": "rk4"}), "TrajectoryError",
                                          "unknown"),
    "replay with an unknown controller": (lambda f: _replay(f, controller="telepathy"), ValueError,
                                          "unknown controller"),
    "replay with a bad divergence threshold": (lambda f: _replay(f, divergence_threshold_m=float("nan")),
                                               ValueError, "divergence threshold"),
}


def _make(env_id, **kw):
    import gymnasium

    import envs  # noqa: F401  (registers the ids)

    return gymnasium.make(env_id, **kw)


def _stepped(env_id, action):
    env = _make(env_id)
    env.reset(seed=0)
    env.step(np.array(action))


def _set_state_inf():
    env = _make("PlanarHopper-v0").unwrapped
    env.reset(seed=0)
    env.set_state(np.zeros(env.model.nq), np.full(env.model.nv, np.inf))


def _problem(**kw):
    from trajopt.problem import Problem

    Problem.for_task("planar_hopper", **kw)


def _with_meta(folder, meta):
    from dataclasses import replace

    replace(_plan(folder), meta=meta)


def _replay(folder, **kw):
    from validate.replay import replay

    replay(_plan(folder), **kw)


@pytest.mark.parametrize("name", list(API_CASES))
def test_bad_input_to_the_python_api_raises_a_clear_error(folder, name):
    from trajopt.trajectory import TrajectoryError

    call, exc_type, words = API_CASES[name]
    exc_type = TrajectoryError if exc_type == "TrajectoryError" else exc_type
    with pytest.raises(exc_type) as info:
        call(folder)
    assert words in str(info.value) and "\n" not in str(info.value).strip(), str(info.value)
