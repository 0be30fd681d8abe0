"""The validation study: every planning contact model × scheme, replayed under every simulator
variant × controller — as Ray tasks, into a result database.

    python -m validate study --robot planar_hopper [--out results/study] [--all] [--quick]
                             [--workers N] [--address auto|ray://HOST:PORT] [--json]

Cells. Per robot, one **solve task** per (contact model, scheme) (``trajopt.solve`` in the worker,
the CLI's defaults: the task's nodes × the scheme's node factor; a hard-contact cell starts
from ``solve``'s own soft start with a free end — the soft cell's plan ends at rest, which
measured a worse start: first-flight drift 4-6 mm instead of 0.5 — so every cell is the CLI's
plan, bit for bit, and no cell waits for another), and one
**replay task** per (plan, simulator variant, controller) (``validate.replay.replay`` with the
CLI's default stop rules — the path followers stop when the base leaves the plan by 0.25 m,
``mpc``, which re-plans to the goal, only when it falls — plus the plan's one-interval defects
in that variant). A replay task takes
its plan from the solve task's result through Ray's object store; the workers need no shared
disk. The driver alone writes: the database :class:`validate.results_db.ResultsDB` at
``<out>/results.sqlite`` (one row per solve and per replay, keyed by a content hash; a
re-run computes only the missing rows and the ones that failed), the artefacts named by the
row keys (plans, simulated trajectories, figures), then from the database:

* ``<out>/<robot>/study.csv`` — one row per replay (and per failed solve), all metrics;
* ``<out>/<robot>/study.md`` — the markdown tables (per plan: controller × variant, and the
  one-interval shooting error of each plan in each variant, :func:`validate.replay.interval_defects`);
* ``<out>/<robot>/heatmap_final_goal_error.png`` — final goal error over plan × variant per controller;
* a figure per (plan, variant) — planned vs simulated base path and contact forces, all
  controllers overlaid — as an artefact (table ``figures``).
"""
from __future__ import annotations

import math

import envs
from assets.outputs import write_csv, write_json, write_text
from assets.provenance import environment, versions_line
from assets.tasks import get_task
from trajopt.contact import CONTACT_MODELS
from trajopt.schemes import SCHEMES
from validate.controllers import CONTROLLERS
from assets.engine import TaskRunner, node_id, ray_session, remote
from trajopt.cells import solve_cell
from validate.metrics import DIVERGENCE_THRESHOLD_M
from validate.results_db import ResultsDB, code_version, content_key, dependency_versions

ROBOTS = tuple(envs.ENV_IDS)
#: seconds one solve stage may take before it counts as failed (IPOPT's max_wall_time)
SOLVE_TIMEOUT_S = 900.0

CSV_FIELDS = ["robot", "plan_id", "plan_contact", "plan_scheme", "status", "solve_status", "solve_time_s",
              "plan_cost", "plan_goal_error_m", "controller", "sim_contact", "success",
              "final_goal_error_m", "base_rmse_m", "state_rmse", "time_to_divergence_s", "max_penetration_m",
              "foot_slip_m", "mujoco_warnings", "stopped", "stop_reason", "t_end_s", "standing",
              "touchdown_error_s", "n_touchdowns_sim", "n_touchdowns_plan", "flight_com_drift_m",
              "plan_flight_com_drift_m", "interval_base_defect_rms_m", "interval_base_defect_max_m",
              "interval_state_defect_rms", "prepare_time_s", "wall_time_s", "real_time_factor", "plan_file", "error"]

#: controllers of a study unless chosen (``ilqr`` is left out: 10–30 s per replay and less
#: reliable than ``mpc``, see validate.controllers.ilqr)
STUDY_CONTROLLERS = ("open_loop", "pd", "tvlqr", "mpc")


# --------------------------------------------------------------------------- keys
def solve_inputs(robot: str, contact: str, scheme: str, timeout, task: str | None = None) -> dict:
    """Everything that determines a solve (its key is the content hash of this; ``warm_start``
    stays in it as None: no cell warm-starts from another, and the keys stay those of earlier
    databases' cold cells). ``timeout``:
    seconds per solve stage, or ``{contact model: seconds}``; ``task``: the robot's task (None:
    its default; the task's scene is part of the MJCF hash)."""
    import assets

    if isinstance(timeout, dict):
        timeout = timeout.get(contact, SOLVE_TIMEOUT_S)

    spec = get_task(robot, task)
    nodes = spec.nodes * SCHEMES[scheme].default_node_factor
    return {"robot": robot, "task": spec.name, "contact": contact, "scheme": scheme, "nodes": nodes,
            "solver": "ipopt", "warm_start": None, "max_wall_time_s": timeout,
            "mjcf_sha256": assets.mjcf_sha256(robot, spec.scene), "code": code_version("assets", "trajopt"),
            "deps": dependency_versions()}


def solve_cells(robot: str, contacts, schemes, timeout, task: str | None = None) -> list[tuple]:
    """The solve cells of ``robot`` as ``(contact, scheme, key, inputs)``, soft first within each
    scheme (hard cells use ``solve``'s own soft start: module docstring)."""
    cells = []
    for scheme in schemes:
        for contact in sorted(contacts, key=lambda c: c != "soft"):
            inputs = solve_inputs(robot, contact, scheme, timeout, task)
            cells.append((contact, scheme, content_key("solve", **inputs), inputs))
    return cells


def replay_inputs(plan_sha256: str, controller: str, variant: str) -> dict:
    """Everything that determines a replay: the plan's bytes (by hash) and how it is replayed."""
    return {"plan_sha256": plan_sha256, "controller": controller, "controller_options": {},
            "sim_contact": variant, "divergence_threshold_m": DIVERGENCE_THRESHOLD_M, "stop_rule": "controller",
            "code": code_version(), "deps": dependency_versions()}


# --------------------------------------------------------------------------- tasks (workers)
def replay_cell(plan: dict, controller: str, variant: str) -> dict:
    """Replay the plan of a solve result (``plan["plan_bytes"]``) with one controller in one
    variant; returns ``{"metrics", "sim_bytes"}``."""
    from trajopt.trajectory import Trajectory
    from validate.replay import interval_defects, replay

    traj = Trajectory.from_bytes(plan["plan_bytes"])
    res = replay(traj, controller, variant)
    metrics = {**res.metrics, **interval_defects(traj, variant), "node_id": node_id()}
    metrics.pop("environment", None)
    return {"metrics": metrics, "sim_bytes": res.sim_trajectory.to_bytes()}


# --------------------------------------------------------------------------- driver
def run_study(robots, out, contacts=None, schemes=None, sim_contacts=None, controllers=None,
              plots: bool = True, timeout: float = SOLVE_TIMEOUT_S, workers: int | None = None,
              address: str | None = None, progress: bool = True, log=print, task: str | None = None) -> dict:
    """Run the study of ``robots`` into the database at ``out``; returns a summary per robot.
    ``task``: one task of the robot(s) instead of each robot's default (outputs then go to
    ``<out>/<robot>-<task>/``).

    Rows already in the database (same content key) are not computed again; failed rows are.
    ``timeout``: IPOPT's wall-clock limit per solve stage, s, or ``{contact model: s}``."""
    from pathlib import Path

    out = Path(out)
    contacts = list(contacts or CONTACT_MODELS)
    schemes = list(schemes or SCHEMES)
    sim_contacts = list(sim_contacts or envs.SIM_CONTACTS)
    controllers = list(controllers or STUDY_CONTROLLERS)
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        raise ValueError(f"unknown controller {unknown[0]!r}; allowed: {', '.join(CONTROLLERS)}")
    with ResultsDB(out) as db, ray_session(workers, address) as ray:
        solve_task, replay_task = remote(solve_cell), remote(replay_cell)
        runner = TaskRunner(desc="study", progress=progress)
        stats = {"solved": 0, "replayed": 0, "reused_solves": 0, "reused_replays": 0, "failed": 0}
        solve_refs = {}

        def submit_replays(robot, contact, scheme, solve_key, plan_sha, plan_ref):
            for variant in sim_contacts:
                for ctrl in controllers:
                    inputs = replay_inputs(plan_sha, ctrl, variant)
                    key = content_key("replay", **inputs)
                    old = db.row("replays", key)
                    if old is not None and old["status"] == "ok":
                        stats["reused_replays"] += 1
                        continue
                    if old is not None:
                        db.delete("replays", key)
                    runner.submit(replay_task, plan_ref, ctrl, variant,
                                  label=("replay", robot, f"{contact}/{scheme}", variant, ctrl, key, solve_key,
                                         plan_sha, inputs),
                                  name=f"{robot} {contact}/{scheme} {variant} {ctrl}")

        for robot in robots:
            for contact, scheme, key, inputs in solve_cells(robot, contacts, schemes, timeout, task):
                old = db.row("solves", key)
                if old is not None and old["status"] in ("ok", "solve_failed"):
                    stats["reused_solves"] += 1
                    if old["status"] == "ok":
                        ref = ray.put({"plan_bytes": db.artefact_bytes(old["plan_file"])})
                        submit_replays(robot, contact, scheme, key, old["plan_sha256"], ref)
                else:
                    if old is not None:
                        db.delete("solves", key)
                    solve_refs[key] = runner.submit(solve_task, inputs,
                                                    label=("solve", robot, f"{contact}/{scheme}", key, inputs),
                                                    name=f"{robot} solve {contact}/{scheme}")

        for label, result, error in runner.finished():
            kind = label[0]
            if kind == "solve":
                _, robot, pid, key, inputs = label
                contact, scheme = pid.split("/")
                metrics = dict(result["metrics"]) if result else {"success": False, "solve_status": error}
                status = "ok" if result and result["plan_bytes"] else "solve_failed"
                if status == "ok":
                    metrics["plan_file"] = db.put_artefact(f"plan_{key}.npz", result["plan_bytes"])
                    stats["solved"] += 1
                else:
                    stats["failed"] += 1
                metrics.update(contact=contact, scheme=scheme, task=inputs["task"], nodes=inputs["nodes"],
                               solver=inputs["solver"], error=error)
                db.put("solves", key, robot, status, inputs, metrics)
                log(f"[{robot}] plan {pid}: {metrics.get('solve_status')}")
                if status == "ok":  # the replays take the plan from the solve task's result
                    submit_replays(robot, contact, scheme, key, metrics["plan_sha256"], solve_refs[key])
            else:
                _, robot, pid, variant, ctrl, key, solve_key, plan_sha, inputs = label
                contact, scheme = pid.split("/")
                if result is None:
                    metrics, status = {"error": error}, "failed"
                    stats["failed"] += 1
                else:
                    metrics, status = dict(result["metrics"]), "ok"
                    metrics["sim_file"] = db.put_artefact(f"sim_{key}.npz", result["sim_bytes"])
                    stats["replayed"] += 1
                metrics.update(solve_key=solve_key, plan_sha256=plan_sha, plan_contact=contact, plan_scheme=scheme,
                               controller=ctrl, sim_contact=variant)
                db.put("replays", key, robot, status, inputs, metrics)
        summary = {}
        for robot in robots:
            folder = out / (robot if task is None else f"{robot}-{task}")
            rows = study_rows(db, robot, contacts, schemes, sim_contacts, controllers, timeout, task)
            write_outputs(db, robot, folder, rows, plots)
            ok = [r for r in rows if r.get("status") == "ok"]
            summary[robot] = {"rows": len(rows), "replays": len(ok),
                              "failed_solves": sorted({r["plan_id"] for r in rows if r.get("status") == "solve_failed"}),
                              "failed_replays": sum(1 for r in rows if r.get("status") == "failed"),
                              "successes": sum(1 for r in ok if r.get("success")),
                              "csv": str(folder / "study.csv"), "markdown": str(folder / "study.md")}
        summary["_run"] = {**stats, "database": str(db.path), "environment": environment()}
    return summary


# --------------------------------------------------------------------------- outputs (from the database)
def study_rows(db: ResultsDB, robot: str, contacts, schemes, sim_contacts, controllers,
               timeout: float = SOLVE_TIMEOUT_S, task: str | None = None) -> list[dict]:
    """The study's rows of ``robot`` for the chosen cells, from the database (current code
    and versions only: the keys are recomputed), in plan × variant × controller order."""
    rows = []
    keys = {(c, sch): key for c, sch, key, _ in solve_cells(robot, contacts, schemes, timeout, task)}
    for contact in contacts:
        for scheme in schemes:
            pid = f"{contact}/{scheme}"
            skey = keys[(contact, scheme)]
            solve = db.row("solves", skey)
            if solve is None:
                continue
            sm = solve["metrics"]
            base = {"robot": robot, "plan_id": pid, "plan_contact": contact, "plan_scheme": scheme,
                    "solve_status": sm.get("solve_status"), "solve_time_s": sm.get("solve_time_s"),
                    "plan_cost": sm.get("cost"), "plan_goal_error_m": sm.get("goal_error_m"),
                    "plan_file": solve.get("plan_file"), "solve_key": skey}
            if solve["status"] != "ok":
                rows.append({**base, "status": "solve_failed", "error": sm.get("error")})
                continue
            for variant in sim_contacts:
                for ctrl in controllers:
                    rkey = content_key("replay", **replay_inputs(solve["plan_sha256"], ctrl, variant))
                    r = db.row("replays", rkey)
                    if r is None:
                        continue
                    m = r["metrics"]
                    row = {**base, **{k: m.get(k) for k in CSV_FIELDS if k in m}, "controller": ctrl,
                           "sim_contact": variant, "status": r["status"], "replay_key": rkey,
                           "sim_file": r.get("sim_file"), "error": m.get("error")}
                    row["n_touchdowns_sim"] = len(m.get("touchdowns_sim_s") or [])
                    row["n_touchdowns_plan"] = len(m.get("touchdowns_plan_s") or [])
                    row["plan_file"] = solve.get("plan_file")
                    rows.append(row)
    return rows


def write_outputs(db: ResultsDB, robot: str, folder, rows: list[dict], plots: bool = True) -> None:
    """CSV, markdown, heat map and the per-cell figures of ``robot``, all read from the database."""
    from trajopt.trajectory import Trajectory
    from validate.plots import cell_figure_bytes, plot_heatmap

    write_csv(folder / "study.csv", rows, CSV_FIELDS)
    write_text(folder / "study.md", markdown(robot, rows))
    write_json(folder / "study.json", {"robot": robot, "environment": environment(), "rows": rows})
    if not plots:
        return
    if any(r.get("status") == "ok" for r in rows):
        plot_heatmap(rows, folder / "heatmap_final_goal_error.png", robot)
    cells: dict = {}
    for r in rows:
        if r.get("status") == "ok":
            cells.setdefault((r["plan_id"], r["sim_contact"]), []).append(r)
    for (pid, variant), mine in cells.items():
        keys = sorted(r["replay_key"] for r in mine)
        fkey = content_key("cell_figure", replays=keys)
        if db.has("figures", fkey):
            continue
        plan = Trajectory.from_bytes(db.artefact_bytes(mine[0]["plan_file"]))
        sims = {r["controller"]: Trajectory.from_bytes(db.artefact_bytes(r["sim_file"])) for r in mine}
        png = cell_figure_bytes(plan, sims, title=f"{robot}: plan {pid}, simulated under {variant}")
        name = db.put_artefact(f"cell_{fkey}.png", png)
        db.put("figures", fkey, robot, "ok", {"replays": keys},
               {"kind": "cell", "plan_id": pid, "sim_contact": variant, "file": name,
                "solve_key": mine[0]["solve_key"]})


def _fmt(x, spec="{:.3f}"):
    if x is None or x == "":
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x)
    return "—" if not math.isfinite(v) else spec.format(v)


def markdown(robot: str, rows: list[dict]) -> str:
    """Markdown: a summary matrix per plan and the long table."""
    lines = [f"# Validation study: {robot}", "",
             "Final goal error (m) / base RMSE (m) / time to divergence (s, — = never), per plan: "
             "controller × simulator variant. Success = within 5 cm of the goal and standing.", "",
             f"Produced with {versions_line()}.", ""]
    plans = list(dict.fromkeys(r["plan_id"] for r in rows))
    for pid in plans:
        mine = [r for r in rows if r["plan_id"] == pid]
        if mine[0].get("status") == "solve_failed":
            lines += [f"## plan {pid}: solve failed ({mine[0].get('solve_status')})", ""]
            continue
        sims = list(dict.fromkeys(r["sim_contact"] for r in mine if r.get("sim_contact")))
        ctrls = list(dict.fromkeys(r["controller"] for r in mine if r.get("controller")))
        lines += [f"## plan {pid} ({mine[0].get('solve_status')}, cost {_fmt(mine[0].get('plan_cost'), '{:.3g}')})", "",
                  "| controller | " + " | ".join(sims) + " |", "|---|" + "---|" * len(sims)]
        for c in ctrls:
            cells = []
            for s in sims:
                r = next((r for r in mine if r.get("controller") == c and r.get("sim_contact") == s), None)
                if r is None or r.get("status") != "ok":
                    cells.append("error")
                    continue
                mark = " ✓" if r.get("success") else ""
                cells.append(f"{_fmt(r['final_goal_error_m'])} / {_fmt(r['base_rmse_m'])} / "
                             f"{_fmt(r['time_to_divergence_s'], '{:.2f}')}{mark}")
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
        dcells = []
        for sname in sims:
            r = next((r for r in mine if r.get("sim_contact") == sname and r.get("interval_base_defect_rms_m") is not None), None)
            dcells.append("—" if r is None else f"{1e3 * r['interval_base_defect_rms_m']:.2f} mm")
        lines.append("| one-interval base defect (RMS) | " + " | ".join(dcells) + " |")
        lines.append("")
    lines += ["## all replays", "",
              "| plan | controller | sim | success | goal err m | base RMSE m | state RMSE | t_div s | stop | "
              "max pen. mm | slip m | warnings | touch-down err s | flight CoM drift mm (plan) |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("status") != "ok":
            lines.append(f"| {r['plan_id']} | {r.get('controller') or '—'} | {r.get('sim_contact') or '—'} | "
                         f"{r.get('status')}: {r.get('solve_status') or r.get('error')} |" + " |" * 10)
            continue
        drift = _fmt(None if r.get("flight_com_drift_m") is None else 1e3 * r["flight_com_drift_m"], "{:.1f}")
        pdrift = _fmt(None if r.get("plan_flight_com_drift_m") is None else 1e3 * r["plan_flight_com_drift_m"], "{:.1f}")
        lines.append(f"| {r['plan_id']} | {r['controller']} | {r['sim_contact']} | {_fmt(r['success'])} | "
                     f"{_fmt(r['final_goal_error_m'])} | {_fmt(r['base_rmse_m'])} | {_fmt(r['state_rmse'], '{:.2f}')} | "
                     f"{_fmt(r['time_to_divergence_s'], '{:.2f}')} | {r.get('stop_reason') or '—'} | "
                     f"{_fmt(1e3 * r['max_penetration_m'], '{:.1f}')} | {_fmt(r['foot_slip_m'])} | "
                     f"{r['mujoco_warnings']} | {_fmt(r.get('touchdown_error_s'))} | {drift} ({pdrift}) |")
    return "\n".join(lines) + "\n"


def write_videos(out, robot: str, controller: str = "mpc") -> dict:
    """An mp4 of every successful-or-not ``controller`` replay of ``robot`` in the study at
    ``out`` that has none yet (artefact ``video_<replay key>.mp4``, table ``figures``, kind
    ``video``); returns ``{"video_<variant>": file}``. Needs a GL backend (VideoError)."""
    from trajopt.trajectory import Trajectory
    from validate.video import write_video

    written = {}
    with ResultsDB(out) as db:
        for r in db.rows("replays", robot=robot, controller=controller, status="ok"):
            vkey = content_key("video", replay=r["key"])
            name = f"video_{r['key']}.mp4"
            if not db.has("figures", vkey):
                sim = Trajectory.from_bytes(db.artefact_bytes(r["sim_file"]))
                write_video(sim, db.artefacts / name)
                db.put("figures", vkey, robot, "ok", {"replay": r["key"]},
                       {"kind": "video", "sim_contact": r["sim_contact"], "file": f"artefacts/{name}",
                        "solve_key": r["solve_key"], "plan_id": f"{r['plan_contact']}/{r['plan_scheme']}"})
            written[f"video_{r['sim_contact']}"] = str(db.folder / "artefacts" / name)
    return written
