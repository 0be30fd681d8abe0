"""The report's Results chapter as one grid: robot × contact model × scheme.

``python -m trajopt reproduce --out results/`` solves every cell (3 robots × 3 contact
models × 4 schemes = 36) as ``python -m trajopt solve`` and the study do: a hard-contact cell
starts from ``solve``'s own soft start (the same robot and scheme with the soft model and a
free end), not from the soft cell's plan, which ends at rest (from that plan the slow step-up
test's hard plan converged 8.2 cm short of its goal). It writes

* ``reproduce.csv`` and ``reproduce.md``: status, iterations, solve time, goal error,
  max defect, max complementarity violation per cell;
* ``plans/<robot>_<contact>_<scheme>.npz`` for the cells that solved;
* ``figures/<robot>_<contact>_<scheme>.png``: report-style figures of those plans.

Every output is written atomically; a failed cell is a row with ``success = False``.
"""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from assets.outputs import write_bytes, write_text
from assets.provenance import environment, versions_line
from assets.tasks import get_task

COLUMNS = ("robot", "task", "contact", "scheme", "nodes", "success", "failure", "status", "iterations",
           "solve_time_s", "solve_cpu_s", "build_time_s", "warm_start", "goal_error_m", "max_defect", "max_complementarity", "plan")


def _num(value, spec: str, scale: float = 1.0) -> str:
    return "—" if value is None else format(scale * value, spec)


def markdown_table(rows: list[dict]) -> str:
    head = ["robot", "contact", "scheme", "N", "status", "iter", "wall [s]", "CPU [s]", "goal err [cm]",
            "max defect", "max compl."]
    lines = [f"Produced with {versions_line()}.", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        ok = "solved" if r["success"] else f"**{r.get('failure') or r['status']}**"
        lines.append(f"| {r['robot']} | {r['contact']} | {r['scheme']} | {r['nodes']} | {ok} | {r.get('iterations')} | "
                     f"{_num(r.get('solve_time_s'), '.2f')} | {_num(r.get('solve_cpu_s'), '.2f')} | "
                     f"{_num(r.get('goal_error_m'), '.2f', 100)} | {_num(r.get('max_defect'), '.1e')} | "
                     f"{_num(r.get('max_complementarity'), '.1e')} |")
    return "\n".join(lines) + "\n"


def csv_text(rows: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def run_grid(out: Path, robots, contacts, schemes, max_wall_time: float = 300.0, plots: bool = True,
             verbose: bool = True, workers: int | None = None, address: str | None = None) -> list[dict]:
    """Solve every cell as a Ray task (each independent: a hard cell makes its own soft start);
    returns the rows (also written under ``out``)."""
    from assets.engine import TaskRunner, ray_session, remote
    from trajopt.cells import solve_cell
    from trajopt.plots import plot_plan
    from trajopt.schemes import get_scheme
    from trajopt.trajectory import Trajectory

    order = {(r, c, s): i for i, (r, s, c) in enumerate((r, s, c) for r in robots for s in schemes for c in contacts)}
    rows: dict = {}
    with ray_session(workers, address):
        task = remote(solve_cell)
        runner = TaskRunner(desc="reproduce", progress=verbose)
        for robot in robots:
            spec = get_task(robot)
            for scheme in schemes:
                nodes = spec.nodes * get_scheme(scheme).default_node_factor
                for contact in sorted(contacts, key=lambda c: c != "soft"):
                    inputs = {"robot": robot, "contact": contact, "scheme": scheme, "nodes": nodes,
                              "max_wall_time_s": max_wall_time}
                    runner.submit(task, inputs, label=(robot, contact, scheme, nodes), name=f"{robot} {contact}/{scheme}")
        for (robot, contact, scheme, nodes), result, error in runner.finished():
            m = result["metrics"] if result else {"success": False, "status": error, "iterations": 0}
            plan_path = None
            if result and result["plan_bytes"]:
                plan_path = out / "plans" / f"{robot}_{contact}_{scheme}.npz"
                write_bytes(plan_path, result["plan_bytes"])
                if plots:
                    plot_plan(Trajectory.from_bytes(result["plan_bytes"]), out / "figures" / f"{robot}_{contact}_{scheme}.png")
            rows[(robot, contact, scheme)] = {
                "robot": robot, "task": get_task(robot).name, "contact": contact, "scheme": scheme, "nodes": nodes,
                **{k: m.get(k) for k in COLUMNS if k in m}, "plan": str(plan_path) if plan_path else "",
                "warm_start": "none" if contact == "soft" else "soft start"}
            done = sorted(rows.values(), key=lambda r: order[(r["robot"], r["contact"], r["scheme"])])
            write_text(out / "reproduce.csv", csv_text(done))
            write_text(out / "reproduce.md", markdown_table(done))
    done = sorted(rows.values(), key=lambda r: order[(r["robot"], r["contact"], r["scheme"])])
    write_text(out / "reproduce.json", json.dumps({"environment": environment(), "rows": done}, indent=1, default=str))
    return done
