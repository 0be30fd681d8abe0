"""A plan library: solved plans as warm starts for new tasks (a motion library).

A new task of a robot starts IPOPT from the library's plan of the same robot, task and contact
model whose goal and start height are nearest, instead of from the shaped guess of
``Problem.guess_state``. The plans are ordinary plan files (``trajopt solve --out DIR/...``) in
one directory; nothing in them is special to the library.

A plan file carries its NLP's primal-dual solution (``Trajectory.nlp_x``, ``nlp_lam_x``,
``nlp_lam_g``). Where the new task's transcription has the same shape (same robot, contact
model, scheme, N, ...), IPOPT restarts from that point with its multipliers
(``solve(warm_duals=True)``), and a hard plan resumes at its last ε. Measured on the planar
hop, goal 1.0 m from the plan of goal 0.8 m (HS, default N, 2026-12-18, iterations): soft 23
primal-dual against 121 from the plan's states alone and 249 from nothing; hard_noslip 54
against 274 and 526.

From a hard-contact plan without its NLP solution the ε homotopy starts at
``LIBRARY_EPS_SCHEDULE`` (the plan already satisfies complementarity to ~1e-6: starting again
at ε = 1e-2 first undoes part of that). Measured on the planar hop, goal 1.0 m from the hard plan of goal 0.8 m (HS,
2026-12-18, iterations; from nothing: noslip 526, Coulomb 813): ε from 1e-2 (the default) 409 /
461, from 1e-3 274 / 412, from 1e-4 554 / 413; through a soft solve from the library's soft plan
and then the default homotopy 436 / 606. From the plan of goal 0.9 m (noslip): 297 / 141 from 1e-2
/ 1e-4. The hard plans of the library mode miss the audit's flight-momentum bar (0.019 m/s
against 0.01), as the library's own plan of goal 0.8 from nothing does (0.020): the scheme's
error at this N (docs/results), not the warm start's.

Together with ``solve(shared_build=True)`` (the IPOPT solvers of a structure built once per
process) this is the planner's batch mode: ``benchmarks.bench_planner library`` measures it.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from trajopt.problem import Problem
from trajopt.trajectory import Trajectory, TrajectoryError

#: the ε stages before ``eps_final`` when the warm start is a hard-contact plan without its NLP solution
LIBRARY_EPS_SCHEDULE = (1e-3, 1e-4)
#: a hard restart from a plan's primal-dual point first holds the plan's contact schedule, stance
#: and flight, sticking and sliding (``solve(contact_schedule=...)``). Measured (default tasks,
#: a two-plan library, by hand 2026-12-25): Coulomb 37 / 36 / 37 iterations (planar / biped /
#: 3D) against 113 / 120 / 93 holding stance only and 299 / 511 / 177 restarting the full NLP,
#: costs within 0.04 % of the full restart's; see docs/results.md, "Batch mode"
LIBRARY_CONTACT_SCHEDULE = "full"


@dataclasses.dataclass(frozen=True)
class LibraryPlan:
    """One plan file of a library: its path and the task it solved."""

    path: Path
    robot: str
    task: str
    contact: str
    scheme: str
    goal: tuple
    initial_height: float

    def distance(self, goal, initial_height: float) -> float:
        """Euclidean distance (m) between the tasks: goal of the base and start height."""
        d = np.asarray(self.goal, float) - np.asarray(goal, float)
        return float(np.sqrt(np.sum(d * d) + (self.initial_height - float(initial_height)) ** 2))


class PlanLibrary:
    """The successful plans (``meta.success``) in ``directory`` (``*.npz``, not recursive).

    Files that are not plans (or fail ``Trajectory.load``'s checks, e.g. an MJCF changed since
    they were planned) are left out and listed in ``skipped`` with the reason."""

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)
        if not self.directory.is_dir():
            raise ValueError(f"plan library {str(self.directory)!r} is not a directory")
        self.plans: list[LibraryPlan] = []
        self.skipped: dict[str, str] = {}
        for path in sorted(self.directory.glob("*.npz")):
            try:
                meta = Trajectory.load(path).meta
            except TrajectoryError as exc:
                self.skipped[path.name] = str(exc)
                continue
            if not meta.get("success") or meta.get("scheme") == "recorded":
                self.skipped[path.name] = "not a successful plan"
                continue
            self.plans.append(LibraryPlan(path, meta["robot"], str(meta.get("task")), str(meta.get("contact")),
                                          meta["scheme"], tuple(meta.get("goal") or ()),
                                          float(meta.get("initial_height") or 0.0)))

    def nearest(self, problem: Problem, scheme: str) -> LibraryPlan | None:
        """The plan of ``problem``'s robot, task and contact model (any scheme; the same
        ``scheme`` first) whose task is nearest; for a hard contact model without such a plan,
        the nearest soft plan of the task. None if the library has neither."""
        meta = problem.meta
        goal, height = meta.get("goal"), meta.get("initial_height", 0.0)
        if goal is None:
            return None

        def best(contact):
            same = [p for p in self.plans if (p.robot, p.task, p.contact) == (meta.get("robot"), meta.get("task"), contact)
                    and len(p.goal) == len(goal)]
            return min(same, key=lambda p: (p.distance(goal, height), p.scheme != scheme, p.path.name), default=None)

        found = best(problem.contact.name)
        if found is None and problem.contact.hard:
            found = best("soft")
        return found


def solve_from_library(problem: Problem, library: PlanLibrary | None, scheme: str = "hermite_simpson",
                       shared_build: bool = True, **solve_kwargs):
    """``trajopt.solve.solve`` warm-started from the library's nearest plan (from nothing if
    it has none): from its primal-dual NLP point where the shapes match (``warm_duals``), else
    from its states, with ``LIBRARY_EPS_SCHEDULE`` after a hard-contact plan. A hard restart
    from a primal-dual point first solves on the neighbour's contact schedule
    (``LIBRARY_CONTACT_SCHEDULE`` unless ``contact_schedule`` is given). The result's plan
    meta names the plan it started from (``warm_start_from``)."""
    from trajopt.solve import solve

    solve_kwargs.setdefault("contact_schedule", LIBRARY_CONTACT_SCHEDULE)
    entry = library.nearest(problem, scheme) if library is not None else None
    warm = Trajectory.load(entry.path) if entry is not None else None
    if warm is not None and warm.nlp_x is None and entry.contact != "soft" and problem.contact.hard:
        solve_kwargs.setdefault("eps_schedule", LIBRARY_EPS_SCHEDULE)  # a plan without its NLP solution
    result = solve(problem, scheme=scheme, warm_start=warm, shared_build=shared_build, warm_duals=True,
                   **solve_kwargs)
    if result.trajectory is not None:
        result.trajectory.meta["warm_start_from"] = (None if entry is None else
                                                     {"file": entry.path.name, "goal": list(entry.goal),
                                                      "initial_height": entry.initial_height, "contact": entry.contact})
    return result
