"""The one trajectory type that crosses package boundaries (docs/ARCHITECTURE.md, "The Trajectory file").

Arrays, with N nodes (all SI units):

================= =============== ===================================================
key               shape           meaning
================= =============== ===================================================
``t``             (N,)            node times, s
``q``, ``v``      (N, nq)         MuJoCo ``qpos``, ``qvel`` order
``a``             (N, nv)         accelerations at the nodes from the plan's dynamics
``u``             (N, nu)         MuJoCo ``ctrl`` order
``contact_force`` (N, nc, 3)      ground reaction at each contact site, world frame, N
``qfrc_external`` (N, nv)         every generalised force the plan's model adds to
                                  MuJoCo's smooth dynamics (contact, mechanical stop)
``u_mid``         (N-1, nu)       optional: interval-midpoint controls (Hermite-Simpson)
``contact_force_mid`` (N-1, nc, 3) optional: contact forces at the interval midpoints, world
                                  frame, N (Hermite-Simpson's collocation points)
``meta``          JSON string     robot, task, goal, contact, scheme, ... (trajopt.plan_meta)
================= =============== ===================================================

so that ``M a + qfrc_bias − qfrc_passive = qfrc_actuator + qfrc_external`` at every node.
Files are written atomically (temporary file in the same folder, then rename).
"""
from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import assets
from assets.tasks import task_scene
from assets.outputs import write_bytes
from assets.tasks import MAX_PLAN_DURATION_S, MAX_PLAN_NODES
from trajopt.plan_meta import PlanMeta, TrajectoryError, check_meta

ARRAY_KEYS = ("t", "q", "v", "a", "u", "contact_force", "qfrc_external")
#: arrays a plan may carry or not: Hermite-Simpson's midpoint values, and the NLP's own
#: primal-dual solution (scaled decision vector y and the multipliers of its bounds and of the
#: constraints, of the last solve stage), a warm start for a task of the same transcription
#: (``trajopt.library``)
OPTIONAL_KEYS = ("u_mid", "contact_force_mid", "nlp_x", "nlp_lam_x", "nlp_lam_g")
NLP_KEYS = ("nlp_x", "nlp_lam_x", "nlp_lam_g")
#: the scheme of a simulated (recorded) trajectory: linear interpolation between samples
RECORDED = "recorded"


@dataclass
class Trajectory:
    """A planned or simulated motion. See the module docstring for shapes and units."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    u: np.ndarray
    contact_force: np.ndarray
    qfrc_external: np.ndarray
    meta: PlanMeta = field(default_factory=dict)
    u_mid: np.ndarray | None = None
    contact_force_mid: np.ndarray | None = None
    nlp_x: np.ndarray | None = None
    nlp_lam_x: np.ndarray | None = None
    nlp_lam_g: np.ndarray | None = None

    def __post_init__(self):
        for key in ARRAY_KEYS:
            setattr(self, key, np.asarray(getattr(self, key), dtype=float))
        for key in OPTIONAL_KEYS:
            if getattr(self, key) is not None:
                setattr(self, key, np.asarray(getattr(self, key), dtype=float))
        self.validate()

    # ------------------------------------------------------------------ checks
    @property
    def N(self) -> int:
        return self.t.shape[0]

    def validate(self) -> None:
        """Raise TrajectoryError unless every array has the documented shape and is finite."""
        check_meta(self.meta)
        N = self.t.shape[0] if self.t.ndim == 1 else -1
        if N < 2 or N > MAX_PLAN_NODES:
            raise TrajectoryError(f"t must be a 1-D array of 2..{MAX_PLAN_NODES} node times, got shape {self.t.shape}")
        if not np.all(np.isfinite(self.t)):
            raise TrajectoryError("t contains NaN or infinite values")
        if np.any(np.diff(self.t) <= 0):
            raise TrajectoryError("node times t must be strictly increasing")
        if self.t[-1] - self.t[0] > MAX_PLAN_DURATION_S:
            raise TrajectoryError(f"the trajectory lasts {self.t[-1] - self.t[0]:.4g} s; at most "
                                  f"{MAX_PLAN_DURATION_S:g} s are allowed")
        nq = self.q.shape[1] if self.q.ndim == 2 else -1
        nu = self.u.shape[1] if self.u.ndim == 2 else -1
        nc = self.contact_force.shape[1] if self.contact_force.ndim == 3 else -1
        expected = {"q": (N, nq), "v": (N, nq), "a": (N, nq), "u": (N, nu),
                    "contact_force": (N, nc, 3), "qfrc_external": (N, nq)}
        for key, shape in expected.items():
            arr = getattr(self, key)
            if arr.shape != shape or -1 in shape:
                raise TrajectoryError(f"{key} must have shape {shape} (N={N} nodes), got {arr.shape}")
        if self.u_mid is not None and self.u_mid.shape != (N - 1, nu):
            raise TrajectoryError(f"u_mid must have shape {(N - 1, nu)}, got {self.u_mid.shape}")
        if self.contact_force_mid is not None and self.contact_force_mid.shape != (N - 1, nc, 3):
            raise TrajectoryError(f"contact_force_mid must have shape {(N - 1, nc, 3)}, got {self.contact_force_mid.shape}")
        nlp = [getattr(self, key) for key in NLP_KEYS]
        if any(a is not None for a in nlp):
            if any(a is None or a.ndim != 1 for a in nlp) or nlp[0].shape != nlp[1].shape:
                raise TrajectoryError("nlp_x, nlp_lam_x and nlp_lam_g go together: 1-D arrays, nlp_lam_x as long as nlp_x")
        for key in (*ARRAY_KEYS, *OPTIONAL_KEYS):
            if getattr(self, key) is not None and not np.all(np.isfinite(getattr(self, key))):
                raise TrajectoryError(f"{key} contains NaN or infinite values")
        robot = self.meta.get("robot")
        if robot is not None and robot not in assets.ROBOTS:
            raise TrajectoryError(f"meta robot {robot!r} is unknown; allowed: {', '.join(assets.ROBOTS)}")
        if "scheme" in self.meta:
            _scheme_class(self.meta["scheme"])
        contact = self.meta.get("contact")
        if contact is not None:
            from trajopt.contact import CONTACT_MODELS

            allowed = list(CONTACT_MODELS) + ["none"]
            if self.meta.get("scheme") != RECORDED and contact not in allowed:
                raise TrajectoryError(f"meta contact {contact!r} is unknown; allowed: {', '.join(allowed)}")

    # ------------------------------------------------------------------ sampling
    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def step_times(self, dt: float) -> np.ndarray:
        """(n+1,) times t_0 + k·dt, k = 0…n, n = ⌊duration / dt⌋: the plan's horizon on a
        simulator's step grid (s)."""
        n = int(np.floor(self.duration / dt + 1e-9))
        return self.t[0] + np.arange(n + 1) * dt

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q(t), v(t), u(t)) at times ``t`` (scalar or (T,)), shapes (T, nq), (T, nv), (T, nu).

        Uses the interpolant of the scheme that produced the plan (cubic Hermite state
        and quadratic control for Hermite-Simpson); linear for recorded trajectories.
        Times outside [t_0, t_N] are clamped to the ends.
        """
        scheme = _scheme_class(self.meta.get("scheme"))()
        return scheme.interpolate(self.t, self.q, self.v, self.a, self.u, self.u_mid, t)

    # ------------------------------------------------------------------ files
    def to_bytes(self) -> bytes:
        """The ``.npz`` file's bytes (what :meth:`save` writes; :meth:`from_bytes` reads)."""
        arrays = {key: getattr(self, key) for key in ARRAY_KEYS}
        for key in OPTIONAL_KEYS:
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        arrays["meta"] = np.array(json.dumps(self.meta, sort_keys=True))
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return buf.getvalue()

    def save(self, path: str | Path) -> Path:
        """Write atomically to ``path`` (.npz); its folder is made if missing."""
        return write_bytes(path, self.to_bytes())

    @classmethod
    def from_bytes(cls, data: bytes, check_mjcf: bool = True) -> "Trajectory":
        """A trajectory from a file's bytes, with the checks of :meth:`load`."""
        return cls._read(io.BytesIO(data), "<bytes>", check_mjcf)

    @classmethod
    def load(cls, path: str | Path, check_mjcf: bool = True) -> "Trajectory":
        """Read and check a trajectory file.

        Raises TrajectoryError if the file is missing, not a trajectory, truncated, has
        wrong shapes, or (``check_mjcf``) was planned for an MJCF that has changed since.
        """
        path = Path(path)
        if not path.is_file():
            raise TrajectoryError(f"plan file {str(path)!r} does not exist")
        return cls._read(path, str(path), check_mjcf)

    @classmethod
    def _read(cls, source, name: str, check_mjcf: bool) -> "Trajectory":
        try:
            with np.load(source, allow_pickle=False) as data:
                missing = [k for k in (*ARRAY_KEYS, "meta") if k not in data.files]
                if missing:
                    raise TrajectoryError(f"{name!r} is not a trajectory file: missing {', '.join(missing)}")
                arrays = {k: data[k] for k in ARRAY_KEYS}
                optional = {k: data[k] for k in OPTIONAL_KEYS if k in data.files}
                meta = json.loads(str(data["meta"]))
            if not isinstance(meta, dict) or "scheme" not in meta or "robot" not in meta:
                raise TrajectoryError(f"{name!r} is not a trajectory file: its meta is not a JSON object "
                                      f"with a robot and a scheme")
        except TrajectoryError:
            raise
        except (zipfile.BadZipFile, OSError, ValueError, EOFError, KeyError) as exc:
            raise TrajectoryError(f"{name!r} is corrupt or truncated ({type(exc).__name__})") from None
        traj = cls(**arrays, meta=meta, **optional)
        if check_mjcf and meta.get("robot") is not None:
            current = assets.mjcf_sha256(meta["robot"], task_scene(meta["robot"], meta.get("task")))
            if meta.get("mjcf_sha256") != current:
                raise TrajectoryError(
                    f"{name!r} was planned for a different MJCF of {meta['robot']} "
                    f"(sha256 {str(meta.get('mjcf_sha256'))[:12]}…, now {current[:12]}…); re-plan it")
        return traj


def _scheme_class(name):
    """The interpolating class of scheme ``name`` (``recorded``: linear); TrajectoryError if unknown."""
    from trajopt.schemes import SCHEMES
    from trajopt.schemes.base import Scheme

    if name == RECORDED:
        return Scheme
    if name not in SCHEMES:
        raise TrajectoryError(f"meta scheme {name!r} is unknown; allowed: {', '.join([*SCHEMES, RECORDED])}")
    return SCHEMES[name]
