"""RL baselines (validate.rl): real stable-baselines3, tiny budgets.

* ``import validate`` (and the RL modules' import) pull in neither stable-baselines3 nor torch;
* smoke: PPO and SAC learn ~2k / ~1k steps on every env, save, load, evaluate on two simulator
  variants, metrics finite with the right keys;
* a fixed known controller (zero control) gives the same metrics through the RL evaluator and
  through plan replay of the same zero-control trajectory (``validate.replay``);
* the cost J of the evaluator agrees with the env's own return (same weights);
* the command line: bad input → one line, exit 2; train/eval/compare write their files.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from assets import ROBOTS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

#: tiny but real: PPO 2 envs × 256 steps × 4 updates; SAC 1000 steps, 700 gradient steps
SMOKE = {
    "ppo": dict(timesteps=2048, n_envs=2, overrides={"batch_size": 128, "n_epochs": 2}),
    "sac": dict(timesteps=1000, n_envs=1, overrides={"learning_starts": 300, "batch_size": 64,
                                                     "policy_kwargs": {"net_arch": [64, 64]}}),
}
METRIC_KEYS = {"success", "final_goal_error_m", "standing", "max_penetration_m", "foot_slip_m",
               "mujoco_warnings", "time_to_divergence_s", "cost_J", "effort", "fell_at_s"}


def test_import_validate_does_not_import_sb3_or_torch():
    code = ("import sys, validate, validate.rl, validate.rl.cli, validate.rl.compare, "
            "validate.rl.evaluate, validate.rl.policy, validate.rl.rollout, validate.rl.train, "
            "validate.rl.wrappers, validate.rl.hyperparams, validate.rl.metrics\n"
            "bad = [m for m in ('stable_baselines3', 'torch') if m in sys.modules]\n"
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One tiny training run per (algo, robot): {(algo, robot): (run_dir, summary)}."""
    from validate.rl.train import train

    base = tmp_path_factory.mktemp("rl")
    out = {}
    for algo, cfg in SMOKE.items():
        for robot in ROBOTS:
            d = base / f"{robot}_{algo}"
            s = train(robot, algo, cfg["timesteps"], seed=1, out=d, n_envs=cfg["n_envs"],
                      overrides=cfg["overrides"], log_every_s=0, stream=open("/dev/null", "w"))
            out[(algo, robot)] = (d, s)
    return out


@pytest.mark.parametrize("algo", ["ppo", "sac"])
@pytest.mark.parametrize("robot", ROBOTS)
def test_smoke_train_save_load_evaluate(runs, algo, robot):
    from validate.rl.evaluate import evaluate, save_evaluation
    from validate.rl.policy import SB3Policy

    run_dir, summary = runs[(algo, robot)]
    assert summary["status"] == "done" and summary["agent_steps"] >= SMOKE[algo]["timesteps"]
    assert summary["env_steps"] == summary["agent_steps"] * info_repeat(run_dir)
    assert summary["wall_clock_s"] > 0
    for f in ("model.zip", "vecnormalize.pkl", "train.json", "progress.csv"):
        assert (run_dir / f).is_file(), f
    info = json.loads((run_dir / "train.json").read_text())
    assert info["robot"] == robot and info["algo"] == algo and info["status"] == "done"

    policy = SB3Policy(run_dir)
    obs = np.zeros(policy.obs_rms.mean.shape)
    u = policy(obs)
    from validate.rl.policy import ctrl_range
    lo, hi = ctrl_range(robot)
    assert u.shape == lo.shape and np.all(u >= lo - 1e-9) and np.all(u <= hi + 1e-9)

    res = evaluate(policy, robot, ["mujoco", "spring_damper"], seeds=[0], horizon_s=0.5)
    assert len(res["rows"]) == 2
    for row in res["rows"]:
        assert METRIC_KEYS <= set(row), METRIC_KEYS - set(row)
        for k in ("final_goal_error_m", "cost_J", "effort", "max_penetration_m", "foot_slip_m", "env_return"):
            assert math.isfinite(row[k]), (k, row[k])
        assert isinstance(row["success"], bool)
        assert row["cost_J"] >= 0 and row["effort"] >= 0
    for agg in res["by_sim_contact"].values():
        assert agg["n"] == 1 and 0.0 <= agg["success_rate"] <= 1.0
    jpath, cpath = save_evaluation(res, run_dir)
    assert json.loads(jpath.read_text())["overall"]["n"] == 2
    assert cpath.read_text().count("\n") == 3


def info_repeat(run_dir) -> int:
    return int(json.loads((run_dir / "train.json").read_text())["env"]["action_repeat"])


def _zero_plan(traj):
    from trajopt.trajectory import Trajectory

    meta = dict(traj.meta, scheme="trapezoidal", contact="soft")
    return Trajectory(t=traj.t, q=traj.q, v=traj.v, a=traj.a, u=np.zeros_like(traj.u),
                      contact_force=traj.contact_force, qfrc_external=traj.qfrc_external, meta=meta)


@pytest.mark.parametrize("robot", ROBOTS)
def test_zero_controller_same_metrics_as_plan_replay(robot):
    """Zero control, no reset noise: the RL evaluator at the replay's 2 ms step with the
    replay's stop-on-fall equals ``validate.replay`` (open loop) of the same zero-control
    trajectory, key for key; at the policies' 10 ms step the final state is the same."""
    from validate.metrics import JSON_KEYS
    from validate.replay import replay
    from validate.rl.evaluate import evaluate
    from validate.rl.policy import ConstantPolicy

    policy = ConstantPolicy.zeros(robot)
    res = evaluate(policy, robot, ["mujoco"], seeds=[0], horizon_s=2.0, reset_noise_scale=0.0,
                   frame_skip=1, stop_on_fall=True)
    row = res["rows"][0]
    from validate.rl.rollout import rollout
    traj, _ = rollout(policy, robot, "mujoco", horizon_s=2.0, reset_noise_scale=0.0, frame_skip=1,
                      stop_on_fall=True)
    rep = replay(_zero_plan(traj), "open_loop", "mujoco", stop_on_divergence=False).metrics
    keys = [k for k in JSON_KEYS if k not in ("plan", "controller", "base_rmse_m", "state_rmse",
                                              "time_to_divergence_s")] + ["standing"]
    for k in keys:
        assert row[k] == pytest.approx(rep[k], abs=1e-12), k
    from validate.rl.metrics import task_cost
    rep_cost = task_cost(replay(_zero_plan(traj), "open_loop", "mujoco").sim_trajectory, robot)
    assert row["cost_J"] == pytest.approx(rep_cost["cost_J"], rel=1e-12)

    # compare's planner path (validate.rl.rollout.plan_rollout: the replay set-up, run to t_f)
    # on the same plan equals the policy rollout run to t_f
    from validate.rl.metrics import rl_metrics
    from validate.rl.rollout import plan_rollout
    full, _ = rollout(policy, robot, "mujoco", horizon_s=2.0, reset_noise_scale=0.0, frame_skip=1)
    ptraj, pinfo = plan_rollout(_zero_plan(full), "open_loop", "mujoco")
    assert np.array_equal(ptraj.q, full.q) and np.array_equal(ptraj.u, full.u)
    mp, mf = rl_metrics(ptraj, robot), rl_metrics(full, robot)
    for k in ("success", "final_goal_error_m", "standing", "cost_J", "effort", "fell_at_s", "stopped"):
        assert mp[k] == mf[k], k
    assert pinfo["prepare_time_s"] >= 0

    # the RL control period (frame_skip 5) integrates the same physics steps: same final state
    row5 = evaluate(policy, robot, ["mujoco"], seeds=[0], horizon_s=1.0, reset_noise_scale=0.0)["rows"][0]
    row1 = evaluate(policy, robot, ["mujoco"], seeds=[0], horizon_s=1.0, reset_noise_scale=0.0,
                    frame_skip=1)["rows"][0]
    assert row5["final_goal_error_m"] == pytest.approx(row1["final_goal_error_m"], abs=1e-12)
    assert row5["success"] == row1["success"] and row5["standing"] == row1["standing"]
    assert row5["cost_J"] == pytest.approx(row1["cost_J"], rel=2e-2)


@pytest.mark.parametrize("robot", ROBOTS)
def test_cost_matches_env_return(robot):
    """J's running part and the effort use the env's weights: −return ≈ ∫running + effort."""
    from assets.tasks import get_task
    from validate.rl.metrics import task_cost
    from validate.rl.policy import ConstantPolicy
    from validate.rl.rollout import rollout

    traj, info = rollout(ConstantPolicy.zeros(robot), robot, "mujoco", horizon_s=0.8)
    task = get_task(robot)
    e = np.hstack([traj.q[-1], traj.v[-1]]) - task.goal_state(traj.meta["goal"])
    running = task_cost(traj, robot)["cost_J"] - float(np.sum(task.H() * e * e))
    assert -info["env_return"] == pytest.approx(running + task_cost(traj, robot)["effort"], rel=0.03)


def _cli(*args, json_out=False):
    proc = subprocess.run([sys.executable, "-m", "validate.rl.cli", *args], cwd=ROOT,
                          capture_output=True, text=True)
    return proc


@pytest.mark.parametrize("args, needle", [
    (["train", "--robot", "quadruped", "--algo", "ppo"], "quadruped"),
    (["train", "--robot", "biped", "--algo", "td3"], "td3"),
    (["train", "--robot", "biped", "--algo", "ppo", "--set", "lr=1"], "lr"),
    (["train", "--robot", "biped", "--algo", "ppo", "--timesteps", "-5"], "positive"),
    (["train", "--robot", "biped", "--algo", "ppo", "--rest-bonus", "-1"], "rest-bonus"),
    (["train", "--robot", "biped", "--algo", "ppo", "--goal-starts", "2,0.1"], "goal-starts"),
    (["eval", "/nonexistent/run"], "not an RL run folder"),
    (["eval", "--controller", "zero"], "--robot"),
    (["eval", "--controller", "zero", "--robot", "biped", "--sim-contacts", "rubber"], "rubber"),
    ([], "a command is required"),
])
def test_cli_bad_input_one_line_exit_2(args, needle):
    proc = _cli(*args)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and "Warn" not in ln and "gym.logger" not in ln]
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_cli_eval_zero_and_compare(runs, tmp_path):
    out = tmp_path / "zero"
    proc = _cli("eval", "--controller", "zero", "--robot", "biped", "--sim-contacts", "mujoco",
                "--seeds", "2", "--horizon", "0.3", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["overall"]["n"] == 2 and (out / "eval.json").is_file()

    # compare: the RL runs of the fixture (evaluated on one variant), no planner data
    from validate.rl import compare as C
    from validate.rl.evaluate import evaluate, save_evaluation
    from validate.rl.policy import SB3Policy

    rl_dir = tmp_path / "rl"
    rl_dir.mkdir()
    for (algo, robot), (run_dir, _) in runs.items():
        if robot != "planar_hopper":
            continue
        link = rl_dir / run_dir.name
        link.symlink_to(run_dir)
        save_evaluation(evaluate(SB3Policy(run_dir), robot, ["mujoco"], [0], horizon_s=0.3), link)
    study = tmp_path / "results"
    study.mkdir()
    (study / "study.csv").write_text(
        "robot,plan_contact,controller,sim_contact,success,final_goal_error_m,solve_time_s,prepare_time_s\n"
        "planar_hopper,soft,tvlqr,mujoco,True,0.01,12.0,3.0\n"
        "planar_hopper,soft,tvlqr,smooth,False,0.30,12.0,3.0\n"
        "planar_hopper,soft,open_loop,mujoco,False,0.50,12.0,0.0\n")
    rows = C.compare(study, rl_dir, plans=[], robots=["planar_hopper"], evaluate_missing=False)
    methods = [r["method"] for r in rows]
    assert methods[:3] == ["planner soft + tvlqr", "planner hard_noslip + tvlqr", "planner hard_coulomb + tvlqr"]
    assert methods[3:6] == ["planner soft + mpc", "planner hard_noslip + mpc", "planner hard_coulomb + mpc"]
    assert all(r["source"] == "not available" for r in rows[3:6])  # the study CSV has no MPC rows
    assert sorted(methods[6:]) == ["PPO", "SAC"]
    soft = rows[0]
    assert soft["success_rate"] == 0.5 and soft["success_mujoco"] == 1.0
    assert soft["mean_goal_error_m"] == pytest.approx(0.155) and soft["compute_s"] == pytest.approx(15.0)
    assert rows[1]["source"] == "not available"
    ppo = next(r for r in rows if r["method"] == "PPO")
    ppo_dir = runs[("ppo", "planar_hopper")][0]
    assert ppo["env_steps"] == json.loads((ppo_dir / "train.json").read_text())["env_steps"]
    assert ppo["env_steps"] >= SMOKE["ppo"]["timesteps"] and ppo["n_rollouts"] == 1
    md, cs = C.write(rows, tmp_path / "cmp")
    text = md.read_text()
    assert "| planar_hopper | PPO |" in text and "not available" in text
    assert cs.read_text().splitlines()[0].startswith("robot,method")


def test_training_wrappers_keep_the_env_reward():
    """NormalizedAction maps [-1, 1] onto ctrlrange; RandomGoal sets the env's goal; RespawnOnFall
    restarts a fallen robot without ending the episode; rewards are the env's own."""
    import gymnasium as gym

    from validate.rl.wrappers import NormalizedAction, make_training_env

    env = make_training_env("planar_hopper", goal_range=(0.2, 0.4), respawn_on_fall=True, max_episode_steps=300)
    ref = gym.make("PlanarHopper-v0", terminate_when_fallen=False, max_episode_steps=300)
    obs, _ = env.reset(seed=3)
    goal = env.unwrapped.goal.copy()
    assert 0.2 <= goal[0] <= 0.4 and obs[-1] == pytest.approx(goal[0] - obs[0])
    ref.reset(seed=3, options={"goal": goal})
    lo, hi = ref.unwrapped.model.actuator_ctrlrange.T
    mapping = NormalizedAction(ref)
    assert np.allclose(mapping.action(np.array([-1.0, -1.0])), lo)
    assert np.allclose(mapping.action(np.array([1.0, 1.0])), hi)
    assert np.allclose(mapping.reverse_action(mapping.action(np.array([0.3, -0.2]))), [0.3, -0.2])
    rng = np.random.default_rng(0)
    respawned = 0
    for k in range(300):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        ctrl = mapping.action(a)
        if respawned == 0:
            _, r_ref, _, _, _ = ref.step(ctrl)
            assert r == r_ref
        if info["respawned"]:
            respawned += 1
            q0, _ = env.unwrapped.task.initial_state()
            assert np.allclose(env.unwrapped.data.qpos, q0, atol=6e-3) and not term
        assert not term
        if trunc:
            break
    assert respawned >= 1 and trunc and k == 299
    assert np.array_equal(env.unwrapped.goal, goal)  # the goal survives the restarts


def test_rest_bonus_pays_the_success_condition_and_goal_starts_stand_on_the_goal():
    """GoalStarts(p=1) starts the episode standing on its goal with base speed <= v; RestBonus adds
    exactly b·dt·(1 − |v_base|/0.25) while the base is within 5 cm of the goal with the foot down,
    and nothing after the base is moved 10 cm away (same step otherwise)."""
    from validate.rl.wrappers import make_training_env

    env = make_training_env("planar_hopper", goal=[0.7], rest_bonus=4.0, goal_starts=(1.0, 0.1), normalize_action=False)
    env.reset(seed=1)
    base = env.unwrapped
    q, v = base.data.qpos.copy(), base.data.qvel.copy()
    assert q[0] == pytest.approx(0.7) and np.all(np.abs(v[:2]) <= 0.1) and np.all(v[2:] == 0)
    hold = np.array([0.0, 0.0])
    _, r, _, _, info = env.step(hold)
    speed = float(np.linalg.norm(base.data.qvel[:2]))
    assert info["rest_bonus"] == pytest.approx(4.0 * base.dt * max(0.0, 1 - speed / 0.25), rel=1e-12)
    assert info["rest_bonus"] > 0 and r == pytest.approx(info["reward_goal"] + info["reward_ctrl"] + info["rest_bonus"])
    base.set_state(q + np.r_[0.1, 0, 0, 0, 0], v)
    _, r, _, _, info = env.step(hold)
    assert info["rest_bonus"] == 0.0 and r == info["reward_goal"] + info["reward_ctrl"]


def test_plan_starts_put_the_robot_on_the_plan_shifted_to_the_episode_goal(tmp_path):
    """PlanStarts(p=1): each episode starts at one of the plan's states sampled at the env's step
    times (``plan_start_s`` = k·dt), moved along x by (episode goal − plan goal); the rest of the
    state is the plan's, and the observation's goal offset is the plan's offset to its own goal.
    Also: a plan of another robot is refused from the command line (one line, exit 2)."""
    from validate.rl.rollout import rollout
    from validate.rl.policy import ConstantPolicy
    from validate.rl.wrappers import make_training_env

    rec, _ = rollout(ConstantPolicy.zeros("planar_hopper"), "planar_hopper", horizon_s=0.6,
                     reset_noise_scale=0.0, frame_skip=1)
    plan = _zero_plan(rec)
    path = plan.save(tmp_path / "plan.npz")
    plan_goal = float(plan.meta["goal"][0])
    env = make_training_env("planar_hopper", goal=[0.7], plan_starts=(str(path), 1.0), normalize_action=False)
    base = env.unwrapped
    times = set()
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        s = info["plan_start_s"]
        times.add(s)
        q, v, _ = plan.sample(s)
        assert s == pytest.approx(round(s / base.dt) * base.dt, abs=1e-12) and 0 <= s <= plan.duration
        assert base.data.qpos[0] == pytest.approx(q[0, 0] + 0.7 - plan_goal, abs=1e-12)
        assert np.allclose(base.data.qpos[1:], q[0, 1:], atol=1e-12) and np.allclose(base.data.qvel, v[0], atol=1e-12)
        assert obs[-1] == pytest.approx(plan_goal - q[0, 0], abs=1e-12)
    assert len(times) >= 4  # not always the same state

    other, _ = rollout(ConstantPolicy.zeros("biped"), "biped", horizon_s=0.2, reset_noise_scale=0.0)
    bad = _zero_plan(other).save(tmp_path / "biped.npz")
    proc = _cli("train", "--robot", "planar_hopper", "--algo", "ppo", "--plan-starts", f"{bad},0.5")
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and "Warn" not in ln and "gym.logger" not in ln]
    assert proc.returncode == 2 and len(lines) == 1 and "biped" in lines[0], proc.stderr
    proc = _cli("train", "--robot", "planar_hopper", "--algo", "ppo", "--plan-starts", f"{path},1.5")
    assert proc.returncode == 2 and "plan-starts" in proc.stderr


def test_learning_curves_read_the_periodic_evaluations(tmp_path):
    """A real tiny PPO run with periodic evaluation: ``load_curve`` turns evals.csv into env steps
    (agent steps × action repeat) with the logged metrics, ``first_reached`` picks the first row
    with no fall and goal error ≤ 5 cm (or None), and ``rl curves`` writes the figure and
    reports the same numbers as JSON; a run without evals.csv is a one-line exit 2."""
    import csv as _csv

    from validate.rl.curves import first_reached, load_curve
    from validate.rl.train import train

    run = tmp_path / "run"
    train("planar_hopper", "ppo", 1024, seed=2, out=run, n_envs=2, overrides={"batch_size": 128, "n_epochs": 1},
          eval_every=512, log_every_s=0, stream=open("/dev/null", "w"))
    rows = list(_csv.DictReader(open(run / "evals.csv")))
    c = load_curve(run)
    repeat = json.loads((run / "train.json").read_text())["env"]["action_repeat"]
    assert len(rows) >= 2 and c["env_steps"].tolist() == [int(r["steps"]) * repeat for r in rows]
    assert c["goal_error_m"].tolist() == [float(r["final_goal_error_m"]) for r in rows]
    ok = [i for i, r in enumerate(rows) if float(r["fell_rate"]) == 0 and float(r["final_goal_error_m"]) <= 0.05]
    hit = first_reached(c)
    assert (hit is None) == (not ok) and (hit is None or hit[0] == c["env_steps"][ok[0]])
    # a made-up curve that reaches at its third evaluation
    fake = dict(c, env_steps=np.array([0.0, 1.0, 2.0]), minutes=np.array([0.0, 1.0, 2.0]),
                goal_error_m=np.array([0.5, 0.04, 0.01]), fell=np.array([1.0, 0.5, 0.0]))
    assert first_reached(fake) == (2.0, 2.0)

    png = tmp_path / "curves.png"
    proc = _cli("curves", str(run), "--out", str(png), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert png.stat().st_size > 10_000 and out["runs"][0]["evaluations"] == len(rows)
    assert out["runs"][0]["final_goal_error_m"] == pytest.approx(float(rows[-1]["final_goal_error_m"]))
    proc = _cli("curves", str(tmp_path))
    assert proc.returncode == 2 and "evals.csv" in proc.stderr and "Traceback" not in proc.stderr


def test_compare_reuses_its_planner_rollouts_from_the_database_until_the_plan_changes(tmp_path):
    """The planner rollouts of ``rl compare`` are rows of the study's database, keyed by the plan
    file's bytes, tracker, variant, code and versions: a second call reads the row (a value
    planted in it comes back), a plan with other bytes is rolled out afresh, and without a
    database nothing is stored."""
    from validate.results_db import ResultsDB
    from validate.rl import compare as C
    from validate.rl.policy import ConstantPolicy
    from validate.rl.rollout import rollout

    rec, _ = rollout(ConstantPolicy.zeros("planar_hopper"), "planar_hopper", horizon_s=0.3,
                     reset_noise_scale=0.0, frame_skip=1)
    path = _zero_plan(rec).save(tmp_path / "plan.npz")
    db = ResultsDB(tmp_path / "study")
    first = C.planner_row_from_plan("planar_hopper", "soft/x", path, ["mujoco"], 1.0, "open_loop", db)
    rows = db.rows("rollouts")
    assert len(rows) == 1 and first["n_rollouts"] == 1
    assert rows[0]["final_goal_error_m"] == pytest.approx(first["goal_error_mujoco_m"])
    planted = {**rows[0]["metrics"], "final_goal_error_m": 123.0}
    with db.con:
        db.con.execute("UPDATE rollouts SET metrics_json = ? WHERE key = ?", (json.dumps(planted), rows[0]["key"]))
    again = C.planner_row_from_plan("planar_hopper", "soft/x", path, ["mujoco"], 1.0, "open_loop", db)
    assert again["goal_error_mujoco_m"] == 123.0

    shifted = _zero_plan(rec)
    shifted.q[:, 0] += 0.01  # other bytes: rolled out again, a second row
    path2 = shifted.save(tmp_path / "plan.npz")
    fresh = C.planner_row_from_plan("planar_hopper", "soft/x", path2, ["mujoco"], 1.0, "open_loop", db)
    assert fresh["goal_error_mujoco_m"] != 123.0 and len(db.rows("rollouts")) == 2
    files = sorted(tmp_path.rglob("*"))
    uncached = C.planner_row_from_plan("planar_hopper", "soft/x", path2, ["mujoco"], 1.0, "open_loop", None)
    assert uncached["goal_error_mujoco_m"] == fresh["goal_error_mujoco_m"]
    assert len(db.rows("rollouts")) == 2 and sorted(tmp_path.rglob("*")) == files  # nothing stored without a database
    db.close()
