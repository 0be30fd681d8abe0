<!--
  Planar biped with point feet (report: "bipedal walker with point-feet").
  Base: slide x, slide z, hinge pitch on the torso. Each leg: actuated hip and knee
  hinges; point feet (small spheres) with sites left_foot, right_foot.
  The legs lie in the same sagittal plane (drawn 0.1 m apart in y for visibility;
  the y offset does not enter the planar dynamics).
  All numbers are documented in README.md beside this file.
-->
<mujoco model="biped">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <numeric name="soft_contact" data="50 10000 0.2"/>
  </custom>

  <default>
    <default class="biped">
      <joint limited="false" damping="0" armature="0"/>
      <geom contype="0" conaffinity="0" density="0"/>
      <site group="4"/>
      <default class="visual">
        <geom group="2" rgba="0.55 0.45 0.35 1"/>
      </default>
      <default class="collision">
        <geom group="3" contype="1" conaffinity="1" friction="0.8 0.005 0.0001"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.02" group="3" contype="1" conaffinity="1" condim="3"
          friction="0.8 0.005 0.0001" rgba="0.8 0.3 0.2 1"/>
        <site type="sphere" size="0.005"/>
      </default>
      <default class="hip">
        <joint type="hinge" axis="0 1 0" damping="0.1" armature="0.02" limited="true" range="-1.6 1.6"/>
      </default>
      <default class="knee">
        <joint type="hinge" axis="0 1 0" damping="0.1" armature="0.02" limited="true" range="0 2.5"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="torso" childclass="biped">
      <camera name="track" mode="trackcom" pos="0 -3.5 0.2" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <joint name="rootz" type="slide" axis="0 0 1"/>
      <joint name="rooty" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0.1" mass="8" diaginertia="0.1067 0.0917 0.0317"/>
      <geom name="torso" class="visual" type="box" size="0.08 0.1 0.2" pos="0 0 0.1"/>
      <geom name="torso_collision" class="collision" type="box" size="0.08 0.1 0.2" pos="0 0 0.1"/>
      <body name="left_thigh" pos="0 0.1 -0.1">
        <joint name="left_hip" class="hip"/>
        <inertial pos="0 0 -0.2" mass="1.5" diaginertia="0.0205 0.0205 0.0006"/>
        <geom name="left_thigh" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03"/>
        <body name="left_shin" pos="0 0 -0.4">
          <joint name="left_knee" class="knee"/>
          <inertial pos="0 0 -0.2" mass="1" diaginertia="0.0135 0.0135 0.0003"/>
          <geom name="left_shin" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.025"/>
          <geom name="left_foot" class="foot" pos="0 0 -0.4"/>
          <site name="left_foot" class="foot" pos="0 0 -0.4"/>
        </body>
      </body>
      <body name="right_thigh" pos="0 -0.1 -0.1">
        <joint name="right_hip" class="hip"/>
        <inertial pos="0 0 -0.2" mass="1.5" diaginertia="0.0205 0.0205 0.0006"/>
        <geom name="right_thigh" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03"/>
        <body name="right_shin" pos="0 0 -0.4">
          <joint name="right_knee" class="knee"/>
          <inertial pos="0 0 -0.2" mass="1" diaginertia="0.0135 0.0135 0.0003"/>
          <geom name="right_shin" class="visual" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.025"/>
          <geom name="right_foot" class="foot" pos="0 0 -0.4"/>
          <site name="right_foot" class="foot" pos="0 0 -0.4"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_hip" joint="left_hip" gear="1" ctrlrange="-60 60"/>
    <motor name="left_knee" joint="left_knee" gear="1" ctrlrange="-60 60"/>
    <motor name="right_hip" joint="right_hip" gear="1" ctrlrange="-60 60"/>
    <motor name="right_knee" joint="right_knee" gear="1" ctrlrange="-60 60"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 1.05 0 0.3 0.5 -0.2 0.4" ctrl="0 0 0 0"/>
  </keyframe>
</mujoco>
