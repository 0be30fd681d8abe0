"""The robots' MJCF models, shipped inside the package so that a wheel finds them too.

``mjcf_path("planar_hopper")`` is the scene (robot + floor + lights) as an absolute path;
``robot_path`` is the bare robot file that the scene includes.
"""
from __future__ import annotations

from pathlib import Path

MJCF_DIR = Path(__file__).resolve().parent / "mjcf"
ROBOTS = ("planar_hopper", "hopper3d", "biped")


def _check(robot: str) -> None:
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; allowed: {', '.join(ROBOTS)}")


def mjcf_path(robot: str) -> Path:
    """Absolute path of ``assets/mjcf/<robot>/scene.xml`` (robot plus floor at z = 0)."""
    _check(robot)
    return MJCF_DIR / robot / "scene.xml"


def robot_path(robot: str) -> Path:
    """Absolute path of the bare robot file ``assets/mjcf/<robot>/<robot>.xml``."""
    _check(robot)
    return MJCF_DIR / robot / f"{robot}.xml"


def mjcf_sha256(robot: str) -> str:
    """sha256 over every MJCF file of ``robot`` (scene and robot file), in name order.

    A plan records it; loading the plan later checks that the model has not changed.
    """
    import hashlib

    h = hashlib.sha256()
    for f in sorted(mjcf_path(robot).parent.glob("*.xml")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()
