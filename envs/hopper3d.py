"""``Hopper3D-v0``: the report's 3D-Mono-Hopper."""
from __future__ import annotations

from envs.base import ThroughContactEnv


class Hopper3DEnv(ThroughContactEnv):
    r"""
    ## Description
    The report's 3D-Mono-Hopper (``assets/mjcf/hopper3d``): a 5 kg torso on a base of three
    slides (x, y, z) and three hinges (roll x, pitch y, yaw z — ``nq == nv``, no quaternion),
    a ball-socket hip made of three intersecting actuated hinges and the same series-elastic
    leg with mechanical stop as the planar hopper. Point foot (site ``foot``), friction 0.8.
    Task ``hop_diagonal``: start floating, advance 0.5 m in x and in y and stand still there.

    ## Action Space
    ``Box(low, high, (4,), float32)`` from the MJCF ``ctrlrange``:

    | Num | Action                                  | Min  | Max  | Actuator | Joint | Unit |
    |-----|-----------------------------------------|------|------|----------|-------|------|
    | 0   | hip torque about x                      | -20  | 20   | hip_x    | hip_x | N m  |
    | 1   | hip torque about y                      | -20  | 20   | hip_y    | hip_y | N m  |
    | 2   | hip torque about z                      | -5   | 5    | hip_z    | hip_z | N m  |
    | 3   | leg motor position (spring set point u) | -0.1 | 0.15 | leg      | leg   | m    |

    ## Observation Space
    ``Box(-inf, inf, (22,), float64)``:

    | Num   | Observation                     | Joint              | Unit |
    |-------|---------------------------------|--------------------|------|
    | 0–2   | base x, y, height               | rootx, rooty, rootz | m   |
    | 3–5   | torso roll, pitch, yaw          | roll, pitch, yaw   | rad  |
    | 6–8   | hip angles                      | hip_x, hip_y, hip_z | rad |
    | 9     | leg extension r (+ = longer)    | leg                | m    |
    | 10–19 | velocities of 0–9 (qvel)        |                    | m/s, rad/s |
    | 20–21 | goal x − base x, goal y − base y |                   | m    |

    ## Rewards
    As :class:`envs.planar_hopper.PlanarHopperEnv` (task weights of ``hop_diagonal``).

    ## Starting State
    All joints 0, foot ``initial_height`` (default 0.25 m) above the floor, at rest, plus
    uniform noise ±``reset_noise_scale``.

    ## Episode End
    Terminated when fallen: torso height (rootz) < 0.25 m or torso tilt > 1.0 rad
    (cos tilt = cos roll · cos pitch). Truncated after 500 steps (5 s).

    ## Arguments
    As :class:`envs.planar_hopper.PlanarHopperEnv`; ``goal`` is ``(x, y)``, default
    ``(0.5, 0.5)``, range ±1.5 m per axis.
    """

    robot = "hopper3d"
