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


def mjcf_path(robot: str, scene: str | None = None) -> Path:
    """Absolute path of ``assets/mjcf/<robot>/scene.xml`` (robot plus floor at z = 0), or of the
    task scene ``scene`` (a path relative to the robot's folder, e.g. ``terrain/scene_step.xml``:
    the scene plus terrain, see :mod:`assets.terrain`)."""
    _check(robot)
    if scene is None:
        return MJCF_DIR / robot / "scene.xml"
    path = (MJCF_DIR / robot / scene).resolve()
    if not path.is_file() or (MJCF_DIR / robot).resolve() not in path.parents:
        raise ValueError(f"no scene {scene!r} in assets/mjcf/{robot}/")
    return path


def robot_path(robot: str) -> Path:
    """Absolute path of the bare robot file ``assets/mjcf/<robot>/<robot>.xml``."""
    _check(robot)
    return MJCF_DIR / robot / f"{robot}.xml"


def mjcf_sha256(robot: str, scene: str | None = None) -> str:
    """sha256 over every MJCF file of ``robot`` (scene and robot file), in name order, plus the
    task scene ``scene`` when given (terrain scenes live in a subfolder, so the flat scene's
    hash is what it was).

    A plan records it; loading the plan later checks that the model has not changed.
    """
    import hashlib

    h = hashlib.sha256()
    for f in sorted(mjcf_path(robot).parent.glob("*.xml")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    if scene is not None:
        h.update(scene.encode())
        h.update(mjcf_path(robot, scene).read_bytes())
    return h.hexdigest()
