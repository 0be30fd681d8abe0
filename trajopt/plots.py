"""Report-style figures of a plan: CoM and base path, foot positions, ground reaction
forces and controls over time (the report's Results figures)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from assets.outputs import write_bytes
from trajopt.trajectory import Trajectory


def plan_kinematics(traj: Trajectory):
    """(com (N, 3), feet (N, nc, 3)) of a plan from the robot's CasADi model, m."""
    from trajopt.model import RobotModel

    robot = RobotModel.for_plan(traj.meta)
    com = np.array([np.asarray(robot.com(q)).ravel() for q in traj.q])
    feet = np.array([np.asarray(robot.site_pos(q)).reshape(-1, 3) for q in traj.q])
    return com, feet


def plot_plan(traj: Trajectory, path: str | Path, title: str | None = None) -> Path:
    """Write a 2×2 figure (CoM/base, feet, ground reaction force, controls) to ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    com, feet = plan_kinematics(traj)
    t = traj.t
    meta = traj.meta
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    ax[0, 0].plot(t, com[:, 0], label="CoM x")
    ax[0, 0].plot(t, com[:, 2], label="CoM z")
    if len(meta.get("goal_dofs", [0])) > 1:  # a robot that travels in y too
        ax[0, 0].plot(t, com[:, 1], label="CoM y")
    ax[0, 0].plot(t, traj.q[:, 0], "--", label="base x")
    ax[0, 0].set_ylabel("position [m]")
    ax[0, 0].set_title("centre of mass and base")
    names = meta.get("contact_sites", [f"foot {i}" for i in range(feet.shape[1])])
    for i, name in enumerate(names):
        ax[0, 1].plot(t, feet[:, i, 0], label=f"{name} x")
        ax[0, 1].plot(t, feet[:, i, 2], label=f"{name} z")
    ax[0, 1].axhline(0.0, color="k", lw=0.5)
    ax[0, 1].set_title("foot position")
    for i, name in enumerate(names):
        ax[1, 0].plot(t, traj.contact_force[:, i, 2], label=f"{name} F_z")
        ax[1, 0].plot(t, traj.contact_force[:, i, 0], label=f"{name} F_x")
    ax[1, 0].set_ylabel("force [N]")
    ax[1, 0].set_title("ground reaction force")
    for j, name in enumerate(meta.get("actuator_names", [f"u{j}" for j in range(traj.u.shape[1])])):
        ax[1, 1].step(t, traj.u[:, j], where="post", label=name)
    ax[1, 1].set_title("controls (N m; leg: motor position m)")
    for a in ax.ravel():
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    for a in ax[1]:
        a.set_xlabel("t [s]")
    fig.suptitle(title or f"{meta.get('robot')} {meta.get('task')}: {meta.get('contact')} / {meta.get('scheme')}")
    fig.tight_layout()
    return save_figure(fig, path)


def save_figure(fig, path: str | Path) -> Path:
    """Save a matplotlib figure atomically (temporary file, then rename)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    try:
        fig.savefig(buf, dpi=110, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return write_bytes(path, buf.getvalue())
