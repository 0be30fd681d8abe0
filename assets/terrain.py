"""The ground the feet touch, read from an MJCF scene: the floor plane z = 0 plus axis-aligned
boxes (steps, platforms) in the worldbody.

One description serves the planner (CasADi expressions: :meth:`Terrain.distance` with
``ops=casadi``), the external-force simulator variants and the metrics (NumPy floats, same
formula), so that "the foot is on the ground" means the same everywhere; MuJoCo's own
variants collide with the same geoms natively. The twin test compares :meth:`distance` with
MuJoCo's ``mj_geomDistance`` between the foot sphere and each terrain geom.

Signed distance of a point p (the foot sphere's centre; the gap is distance − radius), m:

* floor: ``d_0 = p_z``;
* box with centre c and half sizes h: ``q = |p − c| − h`` per axis,
  ``d = √(Σ max(q_i, 0)² + ε²) − ε + min(max(q_x, q_y, q_z), 0)``, the exact Euclidean
  distance outside (C¹ there; ε = 1e-9 m keeps its gradient finite on the faces) and the
  depth below the nearest face inside (a penetration: piecewise smooth, its gradient jumps
  only on the box's inner diagonals, millimetres from an edge for a shallow penetration);
* the terrain: ``smin_ρ(d_0, d_1, …) = m − ρ log Σ exp(−(d_i − m)/ρ)`` with m = min d_i: equal to
  the nearest surface's distance to within ρ·log(n) where two surfaces are equally near (the
  inner corner at a step's foot) and to exp(−Δ/ρ) relative elsewhere. ρ = ``smoothing``
  (default 5 mm).

Contact frame: the normal is the normalised gradient of the distance; for the planar robots
(motion in x–z) the tangent is the normal turned by −90° about y, ``t = (n_z, 0, −n_x)``,
which is +x on a floor or box top and ∓z on a box's side. Boxes are supported for robots that
move in the x–z plane only (in 3D the tangent frame of a side face would need a second,
nowhere-singular construction; the 3D hopper keeps the flat floor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: default smoothing length ρ of the union of the floor and the boxes, m
SMOOTHING_M = 0.005
_EPS = 1e-9


class TerrainError(ValueError):
    """A scene whose ground the planner cannot describe (rotated boxes, a tilted floor, ...)."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: ``centre`` (3,) and ``half`` sizes (3,), m."""

    centre: tuple
    half: tuple
    name: str = ""

    @property
    def top(self) -> float:
        return self.centre[2] + self.half[2]


def _np_ops():
    return np


class Terrain:
    """Floor at z = 0 plus ``boxes``; ``smoothing`` ρ in m (module docstring)."""

    def __init__(self, boxes: tuple = (), smoothing: float = SMOOTHING_M):
        if not smoothing > 0:
            raise TerrainError(f"terrain smoothing must be a positive length in m, got {smoothing!r}")
        self.boxes = tuple(boxes)
        self.smoothing = float(smoothing)

    @property
    def flat(self) -> bool:
        """Only the floor: every user keeps its z-is-the-gap path, bit for bit."""
        return not self.boxes

    # ------------------------------------------------------------------ from MJCF
    @classmethod
    def from_model(cls, model, smoothing: float = SMOOTHING_M, floor_name: str = "floor") -> "Terrain":
        """The floor plane (a ``plane`` geom named ``floor`` at z = 0, not rotated) and every
        ``box`` geom of the worldbody (axis-aligned: identity orientation) of an MjModel."""
        import mujoco

        boxes = []
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, floor_name)
        if floor < 0:
            raise TerrainError(f"the scene has no geom named {floor_name!r} (the floor plane)")
        if int(model.geom_type[floor]) != int(mujoco.mjtGeom.mjGEOM_PLANE) or abs(model.geom_pos[floor][2]) > 1e-12 \
                or not np.allclose(model.geom_quat[floor], (1, 0, 0, 0)):
            raise TerrainError("the floor must be an unrotated plane geom at z = 0")
        for g in range(model.ngeom):
            if g == floor or int(model.geom_bodyid[g]) != 0:
                continue
            if int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_BOX):
                raise TerrainError(f"terrain geom {g} is not a box: only the floor plane and boxes are supported")
            if not np.allclose(model.geom_quat[g], (1, 0, 0, 0)):
                raise TerrainError(f"terrain box {g} is rotated: only axis-aligned boxes are supported")
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"box{g}"
            boxes.append(Box(tuple(float(v) for v in model.geom_pos[g]), tuple(float(v) for v in model.geom_size[g]),
                             name))
        return cls(tuple(boxes), smoothing)

    # ------------------------------------------------------------------ geometry
    def height(self, x: float, y: float = 0.0, margin: float = 0.0) -> float:
        """Top of the ground below (x, y): the highest box top whose footprint, grown by
        ``margin`` (m), covers it, else 0, m (a margin lifts a guessed foot path over an edge
        before it gets there)."""
        h = 0.0
        for b in self.boxes:
            if abs(x - b.centre[0]) <= b.half[0] + margin and abs(y - b.centre[1]) <= b.half[1] + margin:
                h = max(h, b.top)
        return h

    def distance(self, p, ops=None):
        """Smooth signed distance (m) of the point ``p`` (3,) to the ground: NumPy (default) or
        ``ops=casadi`` for an SX/MX expression (module docstring for the formula)."""
        ca = ops
        if ca is None:
            return self._distance_np(np.asarray(p, dtype=float))
        rho = self.smoothing
        ds = [p[2]]
        for b in self.boxes:
            q = [ca.fabs(p[i] - b.centre[i]) - b.half[i] for i in range(3)]
            outside = ca.sqrt(sum(ca.fmax(qi, 0) ** 2 for qi in q) + _EPS**2) - _EPS
            ds.append(outside + ca.fmin(ca.fmax(ca.fmax(q[0], q[1]), q[2]), 0))
        if len(ds) == 1:
            return ds[0]
        m = ds[0]
        for d in ds[1:]:
            m = ca.fmin(m, d)
        return m - rho * ca.log(sum(ca.exp(-(d - m) / rho) for d in ds))

    def _distance_np(self, p) -> float:
        rho = self.smoothing
        ds = [float(p[2])]
        for b in self.boxes:
            q = [abs(float(p[i]) - b.centre[i]) - b.half[i] for i in range(3)]
            outside = math.sqrt(sum(max(qi, 0.0) ** 2 for qi in q) + _EPS**2) - _EPS
            ds.append(outside + min(max(q), 0.0))
        if len(ds) == 1:
            return ds[0]
        m = min(ds)
        return m - rho * math.log(sum(math.exp(-(d - m) / rho) for d in ds))

    def normal(self, p, h: float = 1e-7) -> np.ndarray:
        """Unit normal (3,) of the ground nearest ``p``: the normalised gradient of
        :meth:`distance` (central differences, NumPy)."""
        p = np.asarray(p, dtype=float)
        if self.flat:
            return np.array([0.0, 0.0, 1.0])
        g = np.zeros(3)
        for i in range(3):
            e = np.zeros(3)
            e[i] = h
            g[i] = (self._distance_np(p + e) - self._distance_np(p - e)) / (2 * h)
        return g / max(np.linalg.norm(g), 1e-12)


def planar_tangent(n):
    """Tangent of a planar (x–z) contact with normal n: n turned by −90° about y, (n_z, 0, −n_x)
    (works for NumPy arrays and CasADi expressions)."""
    return [n[2], 0 * n[0], -n[0]]
