<!--
  3D mono-hopper (report: "3D-Mono-Hopper").
  Base: three slides (x, y, z) and three hinges (roll x, pitch y, yaw z) on the torso,
  so nq == nv. The ball-socket hip is three intersecting actuated hinges (x, y, z).
  The same series-elastic prismatic leg with a mechanical stop as the planar hopper.
  All numbers are documented in README.md beside this file.
-->
<mujoco model="hopper3d">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <numeric name="soft_contact" data="50 10000 0.2"/>
    <numeric name="stop_blend" data="2000"/>
    <!-- planner stop spring-damper beyond the leg range: k_stop [N/m], b_stop [N s/m] -->
    <numeric name="stop_spring" data="20000 150"/>
    <!-- joints whose range ends are mechanical stops in the planner (others: state bounds) -->
    <text name="stop_joints" data="leg"/>
  </custom>

  <default>
    <default class="hopper3d">
      <joint limited="false" damping="0" armature="0"/>
      <geom contype="0" conaffinity="0" density="0"/>
      <site group="4"/>
      <default class="visual">
        <geom group="2" rgba="0.35 0.55 0.45 1"/>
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
        <joint type="hinge" damping="0.05" armature="0.01" limited="true" range="-1.2 1.2"/>
      </default>
      <default class="series_spring">
        <joint damping="40" armature="0.01" limited="true" range="-0.12 0.05"
          solreflimit="0.005 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" childclass="hopper3d">
      <camera name="track" mode="trackcom" pos="-2.2 -2.2 1.2" xyaxes="1 -1 0 0.35 0.35 1"/>
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <joint name="rooty" type="slide" axis="0 1 0"/>
      <joint name="rootz" type="slide" axis="0 0 1"/>
      <!-- roll-pitch-yaw hinges lock at pitch = ±pi/2 (roll and yaw axes align, M singular);
        a small armature keeps M regular there (0 warnings under random controls) -->
      <joint name="roll" type="hinge" axis="1 0 0" armature="0.001"/>
      <joint name="pitch" type="hinge" axis="0 1 0" armature="0.001"/>
      <joint name="yaw" type="hinge" axis="0 0 1" armature="0.001"/>
      <inertial pos="0 0 0" mass="5" diaginertia="0.02773 0.02773 0.04167"/>
      <geom name="torso" class="visual" type="box" size="0.1 0.1 0.06"/>
      <geom name="torso_collision" class="collision" type="box" size="0.1 0.1 0.06"/>
      <body name="leg">
        <joint name="hip_x" class="actuated" axis="1 0 0"/>
        <joint name="hip_y" class="actuated" axis="0 1 0"/>
        <joint name="hip_z" class="actuated" axis="0 0 1"/>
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
    <motor name="hip_x" joint="hip_x" gear="1" ctrlrange="-20 20"/>
    <motor name="hip_y" joint="hip_y" gear="1" ctrlrange="-20 20"/>
    <motor name="hip_z" joint="hip_z" gear="1" ctrlrange="-5 5"/>
    <position name="leg" joint="leg" kp="3000" ctrlrange="-0.1 0.15"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 0 0.8 0 0 0 0 0 0 0.05" ctrl="0 0 0 0.05"/>
  </keyframe>
</mujoco>
