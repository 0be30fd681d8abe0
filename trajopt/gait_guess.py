"""A stepping initial guess for the planar biped's long walks (task ``walk``).

The guess is *not* a contact schedule: nothing in the NLP refers to it, the contact model stays
complementarity-free (soft) or complementarity-constrained (hard) at every node, and IPOPT may
move any foot anywhere. It only starts the solver near a walking gait. Without it the guess is
the base gliding to the goal with the feet dragged in the standing pose, and the soft
Hermite-Simpson plan shuffles (stances R, R, R, L, L: the right foot thrice, then the left
twice); a hip swing without planted feet gave L, R, L, L, R, L (measured, docs/results).

Construction (all in the sagittal plane, SI units):

* footholds: the standing feet (from ``Task.q_stand``) at the start and at the goal; in between
  ``2 k − 1`` alternating footholds (left first: the rear foot) evenly spaced between the front
  foot's start and the rear foot's goal position, the fewest with spacing ≤ ``MAX_SPACING_M``;
* timing: after the ballistic landing of :meth:`Problem.guess_state`, the steps share
  ``WALK_SHARE`` of the remaining time, each a swing over ``SWING_SHARE`` of its slot (the rest
  double support); the last ``1 − WALK_SHARE`` is the goal state;
* swing foot: smoothstep in x between footholds, a ``LIFT_M`` sine arc in z; stance foot planted
  (sphere bottom on the floor);
* base: x at the feet's mean plus the standing offset (which fades out while walking so each
  leg reaches ± half a spacing), z at ``WALK_HEIGHT_M``, the torso upright;
* joints: analytic two-link inverse kinematics of each leg (thigh = shin = ``l``), knee bent
  forward (knee angle ≥ 0, the MJCF's range), velocities by central differences of the poses.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

MAX_SPACING_M = 0.4
WALK_SHARE = 0.85
SWING_SHARE = 0.8
LIFT_M = 0.05
WALK_HEIGHT_M = 0.84
_FD_S = 1e-4


def _smooth(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return 3 * s**2 - 2 * s**3


class BipedWalkGuess:
    """The guessed (nx,) state of ``problem`` (a biped :class:`trajopt.problem.Problem` whose
    start is in the air and whose goal stands ahead) at any time, see the module docstring."""

    def __init__(self, problem, t_land: float):
        r = problem.robot
        mj = r.mj
        self.nv = r.nv
        self.x_goal = problem.x_goal
        stand = problem.x_goal[: r.nv].copy()
        x_start, x_end = float(problem.x0[0]), float(stand[0])
        # leg geometry from the model: hip offset below the torso origin, thigh and shin lengths
        def body(name):
            return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, name)

        self.hip_dz = float(mj.body_pos[body("left_thigh")][2])
        self.l_thigh = -float(mj.body_pos[body("left_shin")][2])
        foot = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, "left_foot")
        self.l_shin = -float(mj.site_pos[foot][2])
        if abs(self.l_thigh - self.l_shin) > 1e-9:
            raise ValueError("the walk guess's inverse kinematics assumes equal thigh and shin lengths")
        geom = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, "left_foot")
        self.radius = float(mj.geom_size[geom][0])
        feet = np.asarray(r.site_pos(stand)).reshape(-1, 3)  # the model's foot sites, (left, right)
        self.stand_offsets = [float(feet[side, 0] - stand[0]) for side in (0, 1)]
        rear, front = (0, 1) if self.stand_offsets[0] <= self.stand_offsets[1] else (1, 0)
        first = x_start + self.stand_offsets[front]
        last = x_end + self.stand_offsets[rear]
        n = max(1, math.ceil((last - first) / MAX_SPACING_M))
        n += 1 - n % 2  # odd, so that the rear foot (which steps first) also steps last
        inner = np.linspace(first, last, n + 1)[1:]  # n footholds after `first`, ending at `last`
        # the sequence of (foot, x): rear foot first, alternating, then the front foot at its goal
        self.steps = [(rear if i % 2 == 0 else front, float(x)) for i, x in enumerate(inner)]
        self.steps.append((front, x_end + self.stand_offsets[front]))
        self.start_feet = [x_start + o for o in self.stand_offsets]
        self.t0 = t_land
        self.t1 = t_land + WALK_SHARE * (problem.duration - t_land)
        self.slot = (self.t1 - self.t0) / len(self.steps)

    def _feet(self, t: float):
        """Foot-centre (x, z) of left and right at time t."""
        feet = [[x, self.radius] for x in self.start_feet]
        for j, (side, x_new) in enumerate(self.steps):
            ta = self.t0 + j * self.slot
            if t <= ta:
                break
            s = (t - ta) / (SWING_SHARE * self.slot)
            x_old = feet[side][0]
            feet[side][0] = x_old + _smooth(s) * (x_new - x_old)
            if s < 1:
                feet[side][1] = self.radius + LIFT_M * math.sin(math.pi * s)
        return feet

    def _pose(self, t: float) -> np.ndarray:
        feet = self._feet(t)
        q = np.zeros(self.nv)
        # the standing offset of the base from the feet's mean fades in over the first step and
        # out over the last one
        w = min(_smooth((t - self.t0) / self.slot), _smooth((self.t1 - t) / self.slot))
        mean = 0.5 * (feet[0][0] + feet[1][0])
        offset = -0.5 * (self.stand_offsets[0] + self.stand_offsets[1])
        q[0] = mean + (1 - w) * offset
        q[1] = WALK_HEIGHT_M
        q[2] = 0.0
        hip_z = q[1] + self.hip_dz
        for side in (0, 1):
            px, pz = feet[side][0] - q[0], feet[side][1] - hip_z
            # out-of-reach feet hang below a bent leg (knee ≥ 2 acos 0.98 = 0.4 rad): near the
            # straight leg the knee angle's slope in d is unbounded
            d = min(math.hypot(px, pz), 0.98 * (self.l_thigh + self.l_shin))
            # equal links: knee angle from the law of cosines; the leg's direction beta
            knee = 2 * math.acos(min(1.0, d / (self.l_thigh + self.l_shin)))
            beta = math.atan2(-px, -pz)
            q[3 + 2 * side], q[4 + 2 * side] = beta - knee / 2, knee
        return q

    def state(self, t: float) -> np.ndarray:
        if t >= self.t1:
            return self.x_goal.copy()
        q = self._pose(t)
        v = (self._pose(t + _FD_S) - self._pose(t - _FD_S)) / (2 * _FD_S)
        return np.concatenate([q, v])
