"""``PlanarHopper-v0``: the report's Planar-Mono-Hopper."""
from __future__ import annotations

from envs.base import ThroughContactEnv


class PlanarHopperEnv(ThroughContactEnv):
    r"""
    ## Description
    The report's Planar-Mono-Hopper (``assets/mjcf/planar_hopper``): a 5 kg torso on a planar
    base (slide x, slide z, hinge pitch), an actuated hip hinge to the leg, and a prismatic leg
    driven through a series spring ``k_l (u − r)`` (k_l = 3000 N/m, a MuJoCo position actuator)
    with a mechanical stop at the ends of its stroke (−0.12 m … 0.05 m). Point foot (sphere,
    r = 0.02 m, site ``foot``), friction 0.8. Task ``hop_forward``: start floating, reach the
    goal 1.0 m ahead and stand still there.

    ## Action Space
    ``Box(low, high, (2,), float32)`` from the MJCF ``ctrlrange``:

    | Num | Action                                   | Min  | Max  | Actuator | Joint | Unit |
    |-----|------------------------------------------|------|------|----------|-------|------|
    | 0   | hip torque                               | -20  | 20   | hip      | hip   | N m  |
    | 1   | leg motor position (spring set point u)  | -0.1 | 0.15 | leg      | leg   | m    |

    ## Observation Space
    ``Box(-inf, inf, (11,), float64)``: the full state plus the base's offset to the goal.

    | Num | Observation                    | Joint | Unit  |
    |-----|--------------------------------|-------|-------|
    | 0   | base x                         | rootx | m     |
    | 1   | base (torso origin) height     | rootz | m     |
    | 2   | torso pitch                    | rooty | rad   |
    | 3   | hip angle                      | hip   | rad   |
    | 4   | leg extension r (+ = longer)   | leg   | m     |
    | 5–9 | velocities of 0–4 (qvel)       |       | m/s, rad/s |
    | 10  | goal x − base x                |       | m     |

    ## Rewards
    ``reward = reward_goal + reward_ctrl`` (see :class:`envs.base.ThroughContactEnv`), the
    report's quadratic goal cost with the task's ``Q`` and a small normalised effort term;
    ``info`` has ``reward_goal``, ``reward_ctrl``, ``goal_cost``, ``effort``,
    ``distance_to_goal``, ``fallen``.

    ## Starting State
    ``Task.initial_state(initial_height)``: all joints 0, foot sphere bottom ``initial_height``
    (default 0.25 m) above the floor, at rest; plus uniform noise ±``reset_noise_scale`` on qpos
    and qvel.

    ## Episode End
    Terminated when fallen: torso height (rootz) < 0.25 m (standing: ≈ 0.50 m) or
    |pitch| > 1.0 rad. Truncated after ``max_episode_steps`` = 500 steps (5 s).

    ## Arguments
    | Parameter | Default | Description |
    |---|---|---|
    | ``goal`` | ``(1.0,)`` | goal base x, m (range ±2 m) |
    | ``frame_skip`` | 5 | physics steps (2 ms) per env step: dt = 0.01 s |
    | ``sim_contact`` | ``"mujoco"`` | ``mujoco``, ``mujoco_stiff``, ``mujoco_soft``, ``mujoco_elliptic``, ``smooth``, ``spring_damper`` (see :mod:`envs.contact_variants`) |
    | ``reset_noise_scale`` | 5e-3 | uniform reset noise on qpos, qvel |
    | ``initial_height`` | 0.25 | foot clearance at reset, m |
    | ``xml_file`` | packaged scene | path of an MJCF scene of this robot |
    | ``terminate_when_fallen`` | True | |
    | ``camera_name``, ``width``, ``height``, ``render_mode`` | ``"track"``, 480, 480, None | rendering |
    """

    robot = "planar_hopper"
