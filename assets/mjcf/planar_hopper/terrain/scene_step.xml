<mujoco model="planar_hopper_step_scene">
  <!-- The planar hopper's scene plus a 10-cm step 0.6 m ahead (task step_up): the box's near
       face at x = 0.6 m, 1 m deep, wide in y. Terrain geoms are the floor plane and
       axis-aligned boxes of the worldbody (assets/terrain.py reads them for the planner). -->
  <include file="../scene.xml"/>

  <worldbody>
    <geom name="step" type="box" pos="1.1 0 0.05" size="0.5 1 0.05" rgba="0.55 0.45 0.35 1"
      friction="0.8 0.005 0.0001" condim="3"/>
  </worldbody>
</mujoco>
