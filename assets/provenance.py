"""What produced a result: the versions of the numerical stack and the code's git commit.

Every plan's meta, replay record, study row, RL run and benchmark carries
:func:`environment` so that a number can be traced to the software that made it. Versions
come from the installed distributions' metadata (nothing heavy is imported: torch and
stable-baselines3 stay unloaded); IPOPT's version from the library CasADi ships.
"""
from __future__ import annotations

import ctypes
import functools
import importlib.util
import platform
import subprocess
from importlib import metadata
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: distribution name → key in :func:`environment`
DISTRIBUTIONS = {"mujoco": "mujoco", "casadi": "casadi", "gymnasium": "gymnasium", "numpy": "numpy",
                 "stable-baselines3": "stable_baselines3", "torch": "torch"}


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def ipopt_version() -> str | None:
    """IPOPT's version as CasADi's bundled ``libipopt`` reports it (``GetIpoptVersion``)."""
    spec = importlib.util.find_spec("casadi")
    if spec is None or not spec.submodule_search_locations:
        return None
    for lib in sorted(Path(next(iter(spec.submodule_search_locations))).glob("libipopt.so*")):
        try:
            fn = ctypes.CDLL(str(lib)).GetIpoptVersion
        except (OSError, AttributeError):
            continue
        parts = [ctypes.c_int() for _ in range(3)]
        fn(*(ctypes.byref(p) for p in parts))
        return ".".join(str(p.value) for p in parts)
    return None


def git_commit() -> str | None:
    """The checkout's commit (``+dirty`` when tracked files differ from it), None outside git."""
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(REPO), "diff", "--quiet", "HEAD", "--"], capture_output=True,
                               timeout=10).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty else "")


@functools.lru_cache(maxsize=1)
def environment() -> dict:
    """``{"python", "mujoco", "casadi", "ipopt", "gymnasium", "numpy", "stable_baselines3",
    "torch", "throughcontact", "git_commit"}`` as strings (None where not installed)."""
    env = {"python": platform.python_version()}
    env.update({key: _version(dist) for dist, key in DISTRIBUTIONS.items()})
    env["ipopt"] = ipopt_version()
    env["throughcontact"] = _version("throughcontact")
    env["git_commit"] = git_commit()
    return env


def versions_line(env: dict | None = None) -> str:
    """One line for tables: ``MuJoCo 4.0.1, CasADi 3.8.2 (IPOPT 3.14.19), ... commit abc1234``."""
    e = env or environment()
    names = (("mujoco", "MuJoCo"), ("casadi", "CasADi"), ("gymnasium", "Gymnasium"),
             ("stable_baselines3", "SB3"), ("numpy", "numpy"), ("python", "Python"))
    parts = []
    for key, label in names:
        if e.get(key):
            parts.append(f"{label} {e[key]}" + (f" (IPOPT {e['ipopt']})" if key == "casadi" and e.get("ipopt") else ""))
    commit = e.get("git_commit")
    if commit:
        parts.append(f"commit {commit[:10]}{'+dirty' if commit.endswith('+dirty') else ''}")
    return ", ".join(parts)


def table_source(command: str, measured: str, env: dict | None = None, machine_note: str = "") -> dict:
    """The ``source`` of a docs/results table (scripts/results_doc.py): the command, when it was
    measured, this machine (cores, architecture, kernel; ``machine_note`` appended) and the
    versions of ``env`` (default: this interpreter's)."""
    import os

    machine = f"{os.cpu_count()} cores ({platform.machine()}, {platform.system()} {platform.release().split('-')[0]})"
    return {"command": command, "measured": measured, "machine": machine + machine_note,
            "versions": versions_line(env or environment()) + " (requirements/lock.txt)"}
