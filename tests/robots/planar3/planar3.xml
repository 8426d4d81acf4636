<!--
  A minimal test robot (robot only): three revolute joints, a tool, the project's names.
  Not a real robot: tests/test_third_robot.py proves with it that a robot needs only its
  files and its RobotSpec (docs/extending.md). Numbers are round estimates of a small arm.

  joint1 (A1): world +z at the base top; joint2 (shoulder) and joint3 (elbow): -y, so that a
  negative angle tilts the arm toward +x, where person 0 stands. Sites: flange (end of
  link3), ft_sensor (the flange face, where a force/torque sensor would sit), tool_tip.
-->
<mujoco model="planar3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic"/>

  <default>
    <default class="planar3">
      <joint solreflimit="0.005 1" damping="0.5" frictionloss="0.1" armature="0.05"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"
              rgba="0.3 0.5 0.8 1"/>
      </default>
      <default class="collision">
        <geom type="capsule" contype="1" conaffinity="2" group="3" density="0"
              rgba="0.3 0.5 0.8 0.3"/>
      </default>
      <site group="4" size="0.005"/>
    </default>
  </default>

  <custom>
    <!-- Joint speed limits (rad/s), read by the FRI-style torque interface. -->
    <numeric name="joint_max_speed_rad_s" data="2.0 2.0 3.0"/>
  </custom>

  <worldbody>
    <body name="base" childclass="planar3">
      <geom name="base_visual" class="visual" type="cylinder" size="0.06 0.05" pos="0 0 0.05"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.06 0.05"
            pos="0 0 0.05"/>
      <body name="link1" pos="0 0 0.1">
        <joint name="joint1" axis="0 0 1" range="-2.9 2.9" actuatorfrcrange="-60 60"/>
        <site name="joint1_torque_site"/>
        <inertial pos="0 0 0.12" mass="2.0" diaginertia="0.012 0.012 0.004"/>
        <geom name="link1_visual" class="visual" fromto="0 0 0 0 0 0.25" size="0.05"/>
        <geom name="link1_collision" class="collision" fromto="0 0 0 0 0 0.25" size="0.05"/>
        <body name="link2" pos="0 0 0.25">
          <joint name="joint2" axis="0 -1 0" range="-2.0 2.0" actuatorfrcrange="-60 60"/>
          <site name="joint2_torque_site" quat="0.7071067811865476 0.7071067811865476 0 0"/>
          <inertial pos="0 0 0.15" mass="2.0" diaginertia="0.017 0.017 0.002"/>
          <geom name="link2_visual" class="visual" fromto="0 0 0 0 0 0.3" size="0.04"/>
          <geom name="link2_collision" class="collision" fromto="0 0 0 0 0 0.3" size="0.04"/>
          <body name="link3" pos="0 0 0.3">
            <joint name="joint3" axis="0 -1 0" range="-2.6 2.6" actuatorfrcrange="-30 30"/>
            <site name="joint3_torque_site" quat="0.7071067811865476 0.7071067811865476 0 0"/>
            <inertial pos="0 0 0.12" mass="1.0" diaginertia="0.006 0.006 0.0008"/>
            <geom name="link3_visual" class="visual" fromto="0 0 0 0 0 0.25" size="0.035"/>
            <geom name="link3_collision" class="collision" fromto="0 0 0 0 0 0.25"
                  size="0.035"/>
            <site name="flange" pos="0 0 0.25"/>
            <site name="ft_sensor" pos="0 0 0.25"/>
            <body name="tool" pos="0 0 0.25">
              <inertial pos="0 0 0.05" mass="0.2" diaginertia="0.0002 0.0002 0.00006"/>
              <geom name="tool_visual" class="visual" type="cylinder" size="0.025 0.05"
                    pos="0 0 0.05"/>
              <geom name="tool_collision" class="collision" type="cylinder" size="0.025 0.05"
                    pos="0 0 0.05"/>
              <site name="tool_tip" pos="0 0 0.1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="actuator1" joint="joint1" gear="1" ctrlrange="-60 60" forcerange="-60 60"/>
    <motor name="actuator2" joint="joint2" gear="1" ctrlrange="-60 60" forcerange="-60 60"/>
    <motor name="actuator3" joint="joint3" gear="1" ctrlrange="-30 30" forcerange="-30 30"/>
  </actuator>

  <sensor>
    <torque name="joint1_torque" site="joint1_torque_site"/>
    <torque name="joint2_torque" site="joint2_torque_site"/>
    <torque name="joint3_torque" site="joint3_torque_site"/>
  </sensor>

  <keyframe>
    <!-- Shoulder 0.6 rad and elbow 1.6 rad toward +x: the flange 0.37 m ahead of and
         0.45 m above the base plate, the tool pointing forward and down. -->
    <key name="home" qpos="0 -0.6 -1.6"/>
  </keyframe>
</mujoco>
