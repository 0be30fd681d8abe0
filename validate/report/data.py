"""From the result database to the report's one JSON blob (:func:`extract`).

Everything the pages show comes from ``RESULTS/results.sqlite`` (opened read-only) and the
artefacts its rows name; the only other file read is the optional ``RESULTS/peers.json``.

Cells. Per robot, the newest solve of each (contact model, scheme) is *the plan*; older
solves of the same cell (other code, other versions, another timeout) are counted as
superseded and left out, and so are replays of a superseded plan. Per plan, the newest replay
of each (simulator variant, controller) is the cell. For a study run once with one code
version this is exactly :func:`validate.study.study_rows`.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from assets.provenance import environment, versions_line
from assets.tasks import TASKS
from validate.report.scale import METRICS, resolve
from validate.results_db import COLUMNS, ResultsDB

PEERS_FILE = "peers.json"
#: replay metrics shown on a cell page (besides the heat map's), in this order
CELL_METRICS = ("success", "final_goal_error_m", "base_rmse_m", "state_rmse", "time_to_divergence_s",
                "interval_base_defect_rms_m", "interval_base_defect_max_m", "interval_state_defect_rms",
                "max_penetration_m", "foot_slip_m", "mujoco_warnings", "stop_reason", "t_end_s", "standing",
                "touchdown_error_s", "flight_com_drift_m", "plan_flight_com_drift_m", "prepare_time_s",
                "wall_time_s", "real_time_factor", "error")
#: a plan's solve figures, in this order
SOLVE_FIELDS = ("solve_status", "success", "iterations", "solve_time_s", "solve_cpu_s", "build_time_s", "cost",
                "goal_error_m", "max_defect", "max_dynamics_residual", "max_complementarity", "nodes", "solver",
                "failure", "error")


def _num(v):
    """A JSON-safe number or the value itself (NaN/inf → None)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _newest(rows: list[dict], key) -> dict:
    """{key(row): the newest row} (by ``created``, then insertion order)."""
    out: dict = {}
    for r in rows:
        k = key(r)
        if k not in out or (r.get("created") or 0) >= (out[k].get("created") or 0):
            out[k] = r
    return out


def _order(values, preferred) -> list:
    """``values`` in the registry's order (``preferred``), unknown ones after, sorted."""
    values = set(values)
    first = [v for v in preferred if v in values]
    return first + sorted(values - set(first))


def _plan_environment(db: ResultsDB, solve: dict) -> dict | None:
    """The ``environment`` recorded in the plan file's meta (None if it cannot be read)."""
    if solve.get("status") != "ok" or not solve.get("plan_file"):
        return None
    try:
        import numpy as np
        import io

        with np.load(io.BytesIO(db.artefact_bytes(solve["plan_file"])), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
    except (OSError, ValueError, KeyError):
        return None
    return meta.get("environment")


def extract(results: str | Path) -> dict:
    """The report's data: robots (plans, variants, controllers, cells, solves, colour scales),
    RL rows, peers, provenance. ValueError (bad input) when ``results`` is no study folder."""
    import envs
    from trajopt.contact import CONTACT_MODELS
    from trajopt.schemes import SCHEMES
    from validate.controllers import CONTROLLERS

    results = Path(results)
    db = ResultsDB.read_only(results)
    try:
        solves_all = db.rows("solves")
        replays_all = db.rows("replays")
        figures = db.rows("figures")
        rollouts = db.rows("rollouts")
        rl_evals = db.rows("rl_evals")
        # one section per robot and task: ``planar_hopper`` for a robot's default task,
        # ``planar_hopper-step_up`` for another (validate study --task), so that the cells of
        # two tasks never supersede each other
        def group(s):
            task = (s.get("inputs") or {}).get("task")
            default = TASKS.get(s["robot"], {})
            return s["robot"] if task is None or task == next(iter(default), None) else f"{s['robot']}-{task}"

        groups = {}
        for s in solves_all:
            groups.setdefault(group(s), []).append(s)
        robots = _order(set(groups), list(envs.ENV_IDS))
        blob = {"source": str(results), "versions_line": versions_line(), "environment": environment(),
                "metrics": {k: {"label": v["label"], "unit": v["unit"]} for k, v in METRICS.items()},
                "robots": [], "superseded": {"solves": 0, "replays": 0}, "artefacts": {}}
        cell_figs = _newest([f for f in figures if f["status"] == "ok" and f.get("kind") == "cell"],
                            lambda f: (f.get("solve_key"), f.get("sim_contact")))
        videos = _newest([f for f in figures if f["status"] == "ok" and f.get("kind") == "video"],
                         lambda f: f["inputs"].get("replay"))
        for robot in robots:
            mine = groups[robot]
            plans = _newest(mine, lambda s: (s.get("contact"), s.get("scheme")))
            blob["superseded"]["solves"] += len(mine) - len(plans)
            solve_keys = {s["key"] for s in plans.values()}
            all_keys = {s["key"] for s in mine}
            reps = [r for r in replays_all if r.get("solve_key") in all_keys]
            current = _newest([r for r in reps if r.get("solve_key") in solve_keys],
                              lambda r: (r["solve_key"], r.get("sim_contact"), r.get("controller")))
            blob["superseded"]["replays"] += len(reps) - len(current)
            order = [(c, s) for c in CONTACT_MODELS for s in SCHEMES]
            plan_list = sorted(plans.values(), key=lambda s: (order.index((s["contact"], s["scheme"]))
                                                              if (s["contact"], s["scheme"]) in order else 10 ** 6,
                                                              s["contact"], s["scheme"]))
            solves = []
            for s in plan_list:
                m = s["metrics"]
                entry = {"key": s["key"], "plan_id": f"{s['contact']}/{s['scheme']}", "contact": s["contact"],
                         "scheme": s["scheme"], "status": s["status"],
                         **{f: _num(s.get(f, m.get(f)) if f in COLUMNS["solves"] else m.get(f)) for f in SOLVE_FIELDS},
                         "audit": m.get("audit"), "stages": m.get("stages"), "plan_file": s.get("plan_file"),
                         "inputs": s["inputs"], "plan_environment": _plan_environment(db, s)}
                solves.append(entry)
            by_key = {s["key"]: s for s in solves}
            cells = []
            for r in current.values():
                m = r["metrics"]
                solve = by_key[r["solve_key"]]
                fig = cell_figs.get((r["solve_key"], r.get("sim_contact")))
                vid = videos.get(r["key"])
                cells.append({"key": r["key"], "robot": robot, "solve_key": r["solve_key"], "plan_id": solve["plan_id"],
                              "plan_contact": solve["contact"], "plan_scheme": solve["scheme"],
                              "variant": r["sim_contact"], "controller": r["controller"], "status": r["status"],
                              "metrics": {k: _num(r.get(k, m.get(k)) if k in COLUMNS["replays"] else m.get(k))
                                          for k in CELL_METRICS},
                              "figure": fig["file"] if fig else None, "video": vid["file"] if vid else None,
                              "sim_file": r.get("sim_file"), "inputs": r["inputs"]})
            variants = _order({c["variant"] for c in cells}, list(envs.SIM_CONTACTS))
            controllers = _order({c["controller"] for c in cells}, list(CONTROLLERS))
            plan_ids = [s["plan_id"] for s in solves]
            cells.sort(key=lambda c: (plan_ids.index(c["plan_id"]), variants.index(c["variant"]),
                                      controllers.index(c["controller"])))
            horizon = max((c["metrics"]["t_end_s"] or 0.0 for c in cells), default=0.0) or None
            scales = {k: resolve(k, [c["metrics"][k] for c in cells if c["status"] == "ok"], horizon)
                      for k in METRICS}
            blob["robots"].append({"robot": robot, "plans": plan_ids, "variants": variants,
                                   "controllers": controllers, "scales": scales, "cells": cells, "solves": solves})
        blob["rollouts"] = [{"robot": r["robot"], "status": r["status"],
                             **{k: _num(r.get(k)) for k in COLUMNS["rollouts"]}} for r in rollouts]
        blob["rl_evals"] = [{"robot": r["robot"], "status": r["status"],
                             **{k: _num(r.get(k)) for k in COLUMNS["rl_evals"]}} for r in rl_evals]
    finally:
        db.close()
    blob["peers"] = _peers(results / PEERS_FILE)
    return blob


def _peers(path: Path):
    """The optional peer comparison: ``peers.json`` as it is (a list of row objects, or an
    object of such lists); ValueError when it exists but is not JSON."""
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{str(path)!r} is not readable JSON ({exc})") from None
