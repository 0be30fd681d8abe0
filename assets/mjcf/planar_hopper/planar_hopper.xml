<!--
  Planar mono-hopper (report: "Planar-Mono-Hopper").
  Base: slide x, slide z, hinge pitch on the torso. Actuated hip hinge to the leg.
  The prismatic leg is driven through a series spring: a position actuator with
  kp = k_l gives the leg force k_l (u - r), u being the motor position (the control).
  The leg stroke ends at a mechanical stop: a joint range in MuJoCo (stiff solreflimit);
  the planner models it by the report's smooth spring-damper blend (custom numerics).
  All numbers are documented in README.md beside this file.
-->
<mujoco model="planar_hopper">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <!-- planner soft contact (report): f0 [N], kappa [N/m], upsilon_hat [m/s] -->
    <numeric name="soft_contact" data="50 10000 0.2"/>
    <!-- planner and `smooth` variant: Hunt-Crossley dissipation c [s/m] of the soft contact -->
    <numeric name="soft_contact_damping" data="3"/>
    <!-- planner smooth mechanical stop (report eq. F_k,smooth): blend sharpness kappa [1/m] -->
    <numeric name="stop_blend" data="2000"/>
    <!-- planner stop spring-damper beyond the leg range: k_stop [N/m], b_stop [N s/m] -->
    <numeric name="stop_spring" data="20000 150"/>
    <!-- joints whose range ends are mechanical stops in the planner (others: state bounds) -->
    <text name="stop_joints" data="leg"/>
  </custom>

  <default>
    <default class="planar_hopper">
      <joint limited="false" damping="0" armature="0"/>
      <geom contype="0" conaffinity="0" density="0"/>
      <site group="4"/>
      <default class="visual">
        <geom group="2" rgba="0.35 0.45 0.6 1"/>
      </default>
      <default class="collision">
        <geom group="3" contype="1" conaffinity="1" friction="0.8 0.005 0.0001"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.02" group="3" contype="1" conaffinity="1" condim="3"
          friction="0.8 0.005 0.0001" rgba="0.8 0.3 0.2 1"/>
        <site type="sphere" size="0.005"/>
      </default>
      <default class="actuated">
        <joint damping="0.05" armature="0.01"/>
      </default>
      <default class="series_spring">
        <joint damping="40" armature="0.01" limited="true" range="-0.12 0.05"
          solreflimit="0.005 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" childclass="planar_hopper">
      <camera name="track" mode="trackcom" pos="0 -3 0.3" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <joint name="rootz" type="slide" axis="0 0 1"/>
      <joint name="rooty" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="5" diaginertia="0.01667 0.04350 0.04817"/>
      <geom name="torso" class="visual" type="box" size="0.15 0.08 0.06"/>
      <geom name="torso_collision" class="collision" type="box" size="0.15 0.08 0.06"/>
      <body name="leg">
        <joint name="hip" class="actuated" type="hinge" axis="0 1 0" limited="true" range="-1.2 1.2"/>
        <inertial pos="0 0 -0.15" mass="1" diaginertia="0.0075 0.0075 0.0005"/>
        <geom name="leg" class="visual" type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03"/>
        <body name="shank" pos="0 0 -0.3">
          <joint name="leg" class="series_spring" type="slide" axis="0 0 -1"/>
          <inertial pos="0 0 -0.1" mass="0.8" diaginertia="0.0027 0.0027 0.0001"/>
          <geom name="shank" class="visual" type="capsule" fromto="0 0 0 0 0 -0.2" size="0.015"/>
          <geom name="foot" class="foot" pos="0 0 -0.2"/>
          <site name="foot" class="foot" pos="0 0 -0.2"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="hip" joint="hip" gear="1" ctrlrange="-20 20"/>
    <position name="leg" joint="leg" kp="3000" ctrlrange="-0.1 0.15"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0.8 0 0 0.05" ctrl="0 0.05"/>
  </keyframe>
</mujoco>
