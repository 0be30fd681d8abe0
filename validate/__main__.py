"""``python -m validate ...`` (see :mod:`validate.cli`)."""
import os

# offscreen rendering for --video unless the caller chose a backend (before mujoco is imported)
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

from validate.cli import main  # noqa: E402

raise SystemExit(main())
