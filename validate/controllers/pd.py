"""``pd``: joint PD on the actuated joints around the planned trajectory, plus the planned
feed-forward.

For each actuator i driving joint j (transmission ``joint``; gear g_i):

    Δτ_j = K_p,j (q_ref,j − q_j) + K_d,j (v_ref,j − v_j)        generalised force, N or N m
    u_i  = u_plan,i + Δτ_j / (g_i · gain_i)

where ``gain_i = actuator_gainprm[i, 0]`` is the actuator's force per unit control. For a motor
(gain 1) the correction is a torque; for the hopper's series-spring **position actuator**
(force k_l (u − r), gain = k_l = 3000 N/m) the same force correction becomes a *motor-position*
offset Δu = Δτ / k_l: the spring turns it into exactly the PD force at the current leg length,
so both kinds of actuator get a PD of the same stiffness in force units.

Gains (documented defaults): a critically damped second-order loop per joint on its own
inertia, K_p = m_j ω², K_d = 2 ζ m_j ω with ω = 2π · ``frequency_hz`` (4 Hz), ζ = ``damping_ratio``
(1), m_j = M_jj the joint's diagonal of the MuJoCo mass matrix at the plan's first state
(armature included).
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

from validate.controllers.base import Controller


class JointPD(Controller):
    name = "pd"

    def __init__(self, frequency_hz: float = 4.0, damping_ratio: float = 1.0):
        if not (frequency_hz > 0 and damping_ratio >= 0):
            raise ValueError("pd needs frequency_hz > 0 and damping_ratio >= 0")
        self.frequency_hz = float(frequency_hz)
        self.damping_ratio = float(damping_ratio)

    def prepare(self, plan, env, t, X_ref, U_ref):
        super().prepare(plan, env, t, X_ref, U_ref)
        m = env.model
        nv = m.nv
        d = mujoco.MjData(m)
        d.qpos[:] = X_ref[0, :nv]
        mujoco.mj_forward(m, d)
        M = np.zeros((nv, nv))
        mujoco.mj_fullM(m, d, M)
        w = 2 * math.pi * self.frequency_hz
        rows = []
        for i in range(m.nu):
            if int(m.actuator_trntype[i]) != int(mujoco.mjtTrn.mjTRN_JOINT):
                raise ValueError(f"pd supports joint transmissions only (actuator {m.actuator(i).name})")
            jnt = int(m.actuator_trnid[i, 0])
            dof = int(m.jnt_dofadr[jnt])
            scale = float(m.actuator_gear[i, 0] * m.actuator_gainprm[i, 0])
            mj = float(M[dof, dof])
            rows.append((i, dof, mj * w * w / scale, 2 * self.damping_ratio * mj * w / scale, mj))
        self.nv = nv
        self.dofs = np.array([r[1] for r in rows], dtype=int)
        self.kp = np.array([r[2] for r in rows])  # control units per (m or rad)
        self.kd = np.array([r[3] for r in rows])
        self._inertia = [r[4] for r in rows]
        self._names = [m.actuator(i).name for i in range(m.nu)]

    def control(self, k, x):
        xr = self.X_ref[k]
        nv, dofs = self.nv, self.dofs
        return self.U_ref[k] + self.kp * (xr[dofs] - x[dofs]) + self.kd * (xr[nv + dofs] - x[nv + dofs])

    def describe(self):
        return {"frequency_hz": self.frequency_hz, "damping_ratio": self.damping_ratio,
                "kp_per_control_unit": dict(zip(self._names, self.kp.tolist())),
                "kd_per_control_unit": dict(zip(self._names, self.kd.tolist()))}
