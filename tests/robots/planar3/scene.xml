<!--
  Scene of the test robot: the robot on a table, the project's two humans out of reach
  (the frame convention of every phri_envs scene: world origin at the robot's base plate,
  z up, floor 0.75 m below).
-->
<mujoco model="planar3_scene">
  <include file="planar3.xml"/>

  <asset>
    <model name="human" file="../../../phri_envs/assets/human/human.xml"/>
  </asset>

  <worldbody>
    <light name="key_light" pos="0.5 -1 2.5" dir="-0.2 0.4 -1" directional="true"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="0 0 0.05" contype="4"
          conaffinity="0"/>
    <geom name="table" type="box" pos="0 0 -0.376" size="0.3 0.3 0.374" contype="4"
          conaffinity="0"/>
    <frame name="human0_frame" pos="1.5 0 -0.75" euler="0 0 3.14159265">
      <attach model="human" prefix="human0/"/>
    </frame>
    <frame name="human1_frame" pos="0 1.5 -0.75" euler="0 0 -1.57079633">
      <attach model="human" prefix="human1/"/>
    </frame>
  </worldbody>
</mujoco>
