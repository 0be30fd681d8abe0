"""One table: per robot, the planner (each planning contact model, replayed with TVLQR) against
PPO and SAC — success rate, goal error, task cost J and the compute each needed.

Rows, per robot:

* **planner** ``<contact> + tvlqr`` for each planning contact model (``soft``, ``hard_noslip``,
  ``hard_coulomb``). Sources, first that exists: (1) the validation study's CSV(s) under
  ``results/`` (any ``*.csv`` outside ``results/rl`` with columns ``controller``,
  ``sim_contact``, ``success``, ``final_goal_error_m`` and a robot and planning-contact column,
  i.e. ``results/<robot>/study.csv`` of ``python -m validate study``; the ``hermite_simpson``
  plans represent each contact model when the study has several schemes);
  (2) plan files (``plans/*.npz`` or ``--plans``), replayed here with TVLQR through
  ``validate.replay.replay`` on every simulator variant; (3) otherwise the row says
  "not available". Compute = the plan's solve time (``meta["solve_time_s"]``) + the TVLQR
  preparation (``mjd_transitionFD`` linearisation and Riccati sweep, the replay's
  ``prepare_time_s``), wall-clock.
* **PPO / SAC**: every finished run under ``results/rl/*/`` (``train.json`` with status
  ``done``), evaluated by ``rl eval`` (``eval.json`` in the run folder; evaluated here when
  missing). Compute = training wall-clock and env steps (one env step = 0.01 s simulated).

Success rate and means are over all rollouts of the row: the simulator variants (× seeds for
RL). J is the report's task cost over the task's horizon t_f (``validate.rl.metrics``), for
planner rows computed from TVLQR replays of the study's plan files (deterministic: the same
runs the study scored); when those files are missing, the plan's own cost is shown (marked ``*``).
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np

import assets

PLANNER_CONTACTS = ("soft", "hard_noslip", "hard_coulomb")
#: the scheme whose plans represent a contact model when the study has several
PLANNER_SCHEME = "hermite_simpson"
COLUMNS = ("robot", "method", "source", "compute_s", "compute", "env_steps", "n_rollouts",
           "success_mujoco", "success_rate", "mean_goal_error_m", "mean_cost_J", "mean_effort")
_STUDY_NEEDS = {"controller", "sim_contact", "success", "final_goal_error_m"}


def _f(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _truthy(x) -> bool:
    return str(x).strip().lower() in ("1", "true", "yes")


def _mean(values):
    vals = [v for v in (_f(x) for x in values) if v is not None]
    return float(np.mean(vals)) if vals else None


# --------------------------------------------------------------------------- planner rows
def study_rows(results: Path) -> list[dict]:
    """Rows of every validation-study CSV under ``results`` (outside ``results/rl``)."""
    rows = []
    if not results.is_dir():
        return rows
    for path in sorted(results.rglob("*.csv")):
        if "rl" in path.relative_to(results).parts[:1]:
            continue
        try:
            with open(path, newline="") as fh:
                reader = csv.DictReader(fh)
                fields = set(reader.fieldnames or [])
                if not _STUDY_NEEDS <= fields:
                    continue
                for r in reader:
                    r["_file"] = str(path)
                    rows.append(r)
        except (OSError, UnicodeDecodeError, csv.Error):
            continue
    return rows


def _planner_row(robot, contact, replays: list[dict], source: str, solve_s, prepare_s, cost_fallback):
    tv = [r for r in replays if r.get("controller") == "tvlqr"]
    if not tv:
        return None
    j = _mean(r.get("cost_J") for r in tv)
    star = ""
    if j is None and cost_fallback is not None:
        j, star = _f(cost_fallback), "*"
    compute = None if solve_s is None else solve_s + (prepare_s or 0.0)
    mj = [r for r in tv if r.get("sim_contact") == "mujoco"]
    return {"robot": robot, "method": f"planner {contact} + tvlqr", "source": source,
            "compute_s": compute,
            "compute": ("n/a" if solve_s is None else
                        f"solve {solve_s:.1f} s + TVLQR {prepare_s or 0.0:.1f} s") + star,
            "env_steps": None, "n_rollouts": len(tv),
            "success_mujoco": _mean(_truthy(r["success"]) for r in mj) if mj else None,
            "success_rate": _mean(_truthy(r["success"]) for r in tv),
            "mean_goal_error_m": _mean(r.get("final_goal_error_m") for r in tv),
            "mean_cost_J": j, "cost_is_plan_cost": bool(star),
            "mean_effort": _mean(r.get("effort") for r in tv)}


def _replay_costs(plan_file: str, robot: str, variants) -> dict:
    """{sim_contact: J} of TVLQR replays of ``plan_file`` (the study's own plan), {} on failure."""
    from validate.replay import ReplayError, load_plan, replay
    from validate.rl.metrics import task_cost

    try:
        plan = load_plan(plan_file, robot)
    except (ReplayError, ValueError, OSError):
        return {}
    out = {}
    for v in variants:
        res = replay(plan, "tvlqr", v)
        out[v] = task_cost(res.sim_trajectory, robot, plan.meta.get("goal"))["cost_J"]
    return out


def planner_rows_from_study(robot: str, rows: list[dict], scheme: str = PLANNER_SCHEME,
                            replay_costs: bool = True) -> dict:
    """{contact: row} from study CSV rows of ``robot`` (plans of ``scheme`` when the study has
    them, else of its first scheme). With ``replay_costs`` J is computed from TVLQR replays of
    the study's plan file; otherwise the plan's own cost is shown (marked ``*``)."""
    out = {}
    for contact in PLANNER_CONTACTS:
        mine = [r for r in rows if r.get("robot") == robot
                and contact in (r.get("plan_contact"), r.get("contact"), r.get("planning_contact"))]
        if not mine:
            continue
        schemes = sorted({r.get("plan_scheme") or "" for r in mine})
        pick = scheme if scheme in schemes else schemes[0]
        mine = [r for r in mine if (r.get("plan_scheme") or "") == pick]
        label = f"{contact}/{pick}" if pick else contact
        ok = [r for r in mine if r.get("status", "ok") == "ok"]
        if not ok:
            status = next((r.get("solve_status") or r.get("status") for r in mine), "failed")
            out[contact] = {"robot": robot, "method": f"planner {label} + tvlqr",
                            "source": f"study: solve {status}", "compute": "solve failed",
                            "compute_s": _f(mine[0].get("solve_time_s"))}
            continue
        tv = [r for r in ok if r.get("controller") == "tvlqr"]
        if replay_costs and tv and tv[0].get("plan_file") and "cost_J" not in tv[0]:
            costs = _replay_costs(tv[0]["plan_file"], robot, [r["sim_contact"] for r in tv])
            for r in tv:
                if r["sim_contact"] in costs:
                    r["cost_J"] = costs[r["sim_contact"]]
        solve = _mean(r.get("solve_time_s") for r in ok)
        prep = _mean(r.get("prepare_time_s") for r in tv)
        cost = _mean(r.get("plan_cost", r.get("cost")) for r in ok)
        row = _planner_row(robot, label, ok, f"study {Path(ok[0]['_file']).parent.name}/"
                           f"{Path(ok[0]['_file']).name}", solve, prep, cost)
        if row:
            out[contact] = row
    return out


def planner_rows_from_plans(robot: str, plan_files: list[Path], sim_contacts) -> dict:
    """{contact: row} by replaying each plan of ``robot`` with TVLQR on every variant."""
    from trajopt.trajectory import TrajectoryError
    from validate.replay import load_plan, replay
    from validate.rl.metrics import task_cost

    out = {}
    for path in plan_files:
        try:
            plan = load_plan(path)
        except (TrajectoryError, ValueError):
            continue
        contact = plan.meta.get("contact")
        if plan.meta.get("robot") != robot or contact not in PLANNER_CONTACTS or contact in out:
            continue
        if not plan.meta.get("success", False):
            continue
        reps = []
        for variant in sim_contacts:
            res = replay(plan, "tvlqr", variant, plan_name=str(path))
            m = dict(res.metrics)
            m.update(task_cost(res.sim_trajectory, robot, plan.meta.get("goal")))
            reps.append(m)
        row = _planner_row(robot, contact, reps, f"replayed {path.name}", _f(plan.meta.get("solve_time_s")),
                           _mean(r.get("prepare_time_s") for r in reps), None)
        if row:
            out[contact] = row
    return out


# --------------------------------------------------------------------------- RL rows
def rl_runs(rl_dir: Path) -> list[Path]:
    """Finished run folders (``train.json`` status ``done``) under ``rl_dir``."""
    out = []
    if not rl_dir.is_dir():
        return out
    for info in sorted(rl_dir.glob("*/train.json")):
        try:
            if json.loads(info.read_text()).get("status") == "done":
                out.append(info.parent)
        except (OSError, ValueError):
            continue
    return out


def rl_row(run_dir: Path, evaluate_missing: bool = True, sim_contacts=None, seeds=None) -> dict | None:
    info = json.loads((run_dir / "train.json").read_text())
    path = run_dir / "eval.json"
    if not path.is_file():
        if not evaluate_missing:
            return None
        from envs.contact_variants import SIM_CONTACTS
        from validate.rl.evaluate import evaluate, save_evaluation
        from validate.rl.policy import SB3Policy

        res = evaluate(SB3Policy(run_dir), info["robot"], sim_contacts or SIM_CONTACTS,
                       seeds or range(5))
        save_evaluation(res, run_dir)
    res = json.loads(path.read_text())
    rows = res["rows"]
    mj = [r for r in rows if r["sim_contact"] == "mujoco"]
    wall = _f(info.get("wall_clock_s"))
    steps = info.get("env_steps")
    return {"robot": info["robot"], "method": info["algo"].upper(), "source": run_dir.name,
            "compute_s": wall,
            "compute": f"training {wall / 60:.1f} min" if wall is not None else "n/a",
            "env_steps": steps, "n_rollouts": len(rows),
            "success_mujoco": _mean(bool(r["success"]) for r in mj) if mj else None,
            "success_rate": _mean(bool(r["success"]) for r in rows),
            "mean_goal_error_m": _mean(r["final_goal_error_m"] for r in rows),
            "mean_cost_J": _mean(r["cost_J"] for r in rows), "cost_is_plan_cost": False,
            "mean_effort": _mean(r.get("effort") for r in rows)}


# --------------------------------------------------------------------------- table
def compare(results: str | Path = "results", rl_dir: str | Path | None = None,
            plans: list[str | Path] | None = None, robots=assets.ROBOTS, evaluate_missing: bool = True,
            sim_contacts=None, replay_costs: bool = True) -> list[dict]:
    """All rows (dicts with :data:`COLUMNS`), robot by robot: planner rows then RL rows."""
    from envs.contact_variants import SIM_CONTACTS

    results = Path(results)
    rl_dir = Path(rl_dir) if rl_dir is not None else results / "rl"
    variants = list(sim_contacts or SIM_CONTACTS)
    study = study_rows(results)
    plan_files = [Path(p) for p in plans] if plans is not None else sorted(Path("plans").glob("*.npz"))
    runs = rl_runs(rl_dir)
    rows = []
    for robot in robots:
        found = planner_rows_from_study(robot, study, replay_costs=replay_costs)
        missing = [c for c in PLANNER_CONTACTS if c not in found]
        if missing and plan_files:
            found.update({c: r for c, r in planner_rows_from_plans(robot, plan_files, variants).items()
                          if c in missing})
        for contact in PLANNER_CONTACTS:
            rows.append(found.get(contact) or {
                "robot": robot, "method": f"planner {contact} + tvlqr", "source": "not available",
                "compute": "not available"})
        for run in runs:
            info = json.loads((run / "train.json").read_text())
            if info.get("robot") != robot:
                continue
            row = rl_row(run, evaluate_missing, variants)
            if row:
                rows.append(row)
    return rows


def _fmt(x, spec="{:.3f}"):
    if x is None:
        return "—"
    if isinstance(x, float) and not math.isfinite(x):
        return "—"
    return spec.format(x)


def markdown(rows: list[dict]) -> str:
    """The table as GitHub markdown."""
    head = ("| robot | method | compute | env steps | success (mujoco) | success (all variants) "
            "| goal error (m) | cost J | source |")
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        j = _fmt(r.get("mean_cost_J"), "{:.2f}") + ("*" if r.get("cost_is_plan_cost") else "")
        steps = r.get("env_steps")
        lines.append(
            f"| {r['robot']} | {r['method']} | {r.get('compute', '—')} | "
            f"{'—' if steps is None else f'{int(steps):,}'} | "
            f"{_fmt(r.get('success_mujoco'), '{:.0%}')} | {_fmt(r.get('success_rate'), '{:.0%}')} | "
            f"{_fmt(r.get('mean_goal_error_m'))} | {j} | {r.get('source', '')} |")
    return "\n".join(lines) + "\n"


def write(rows: list[dict], out: str | Path) -> tuple[Path, Path]:
    """``<out>.md`` and ``<out>.csv`` (atomic)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    md, cs = out.with_suffix(".md"), out.with_suffix(".csv")
    tmp = md.with_name(f".{md.name}.tmp")
    tmp.write_text(markdown(rows))
    os.replace(tmp, md)
    tmp = cs.with_name(f".{cs.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=[*COLUMNS, "cost_is_plan_cost"], extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, cs)
    return md, cs
