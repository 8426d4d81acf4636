<!--
  KUKA KR5 sixx R650 with an ATI Mini45 F/T sensor and a hand-guiding tool (robot only).

  Kinematics: the Denavit-Hartenberg table of Mariotti et al., Fig. 1 (alpha, d, a, theta
  offset). Every body frame is aligned with the world at q = 0 and sits on its joint axis, so
  the product of exponentials of these axes equals the DH forward kinematics exactly; site
  `dh_base` is DH frame 0 and site `flange` is DH frame 6. The joint angles are the paper's q
  (theta_i = q_i + offset_i).
  Inertials: public URDF of the KR5 sixx R650 (DART, data/urdf/KR5), CAD-like estimates;
  its link frames are world-aligned at q = 0 as ours are, so its COMs are moved along each
  joint axis to our body origin and its tensors are used unchanged.
  Everything else (drives, friction, armature, tool) is an estimate: see README.md.
-->
<mujoco model="kuka_kr5">
  <compiler angle="radian" autolimits="true"/>
  <!-- Elliptic friction cones: with pyramidal ones the normal stiffness of a soft contact
       depends on friction (phri_envs/sim/contact_model.py). -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic"/>

  <default>
    <default class="kr5">
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"
              material="kuka_orange"/>
      </default>
      <default class="collision">
        <geom type="capsule" contype="1" conaffinity="2" group="3" density="0"
              rgba="0.9 0.4 0.1 0.3"/>
      </default>
      <site group="4" size="0.005" rgba="0.1 0.8 0.1 1"/>
    </default>
  </default>

  <asset>
    <material name="kuka_orange" rgba="0.95 0.45 0.05 1"/>
    <material name="kuka_black" rgba="0.12 0.12 0.12 1"/>
    <material name="sensor_silver" rgba="0.75 0.75 0.78 1"/>
    <material name="tool_grey" rgba="0.35 0.37 0.40 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="kr5">
      <inertial pos="-0.0175 0 0.0976" mass="7.586"
                fullinertia="0.04418 0.05843 0.05149 5.37e-7 0.004046 -4.9e-7"/>
      <geom name="base_visual" class="visual" type="cylinder" size="0.1 0.1015"
            pos="0 0 0.1015" material="kuka_black"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.1 0.1015"
            pos="0 0 0.1015"/>
      <site name="dh_base" pos="0 0 0.203"/>

      <!-- Per joint: viscous damping (N m s/rad), Coulomb friction (N m) and reflected rotor
           inertia (kg m^2) are estimates (no public identification); Mariotti et al. stress
           that friction is non-negligible on this robot. -->
      <!-- A1: DH z0 (world +z), 0.203 m above the base plate (public URDF). -->
      <body name="link1" pos="0 0 0.203">
        <joint name="joint1" actuatorfrcrange="-200 200" axis="0 0 1" damping="4" frictionloss="3" armature="0.3" range="-2.96706 2.96706"/>
        <inertial pos="0.0360 -0.0078 0.0865" mass="5.772"
                  fullinertia="0.032702 0.037379 0.034861 -0.0019 0.00937 -0.00197"/>
        <geom name="link1_column_visual" class="visual" fromto="0 0 0 0 0 0.08" size="0.085"/>
        <geom name="link1_column_collision" class="collision" fromto="0 0 0 0 0 0.08"
              size="0.085"/>
        <geom name="link1_housing_visual" class="visual" fromto="0.075 -0.06 0.132 0.075 0.12 0.132"
              size="0.065"/>
        <geom name="link1_housing_collision" class="collision"
              fromto="0.075 -0.06 0.132 0.075 0.12 0.132" size="0.065"/>

        <!-- A2: DH z1 (world +y at q = 0) through o1 = (a1, 0, d1). -->
        <body name="link2" pos="0.075 0 0.132">
          <joint name="joint2" actuatorfrcrange="-200 200" axis="0 1 0" damping="4" frictionloss="3" armature="0.3" range="-1.74533 2.35619"/>
          <inertial pos="0.0061 0.1136 0.1153" mass="4.650"
                    fullinertia="0.066346 0.070408 0.010282 0.00017365 0.00058619 -0.0020307"/>
          <geom name="link2_arm_visual" class="visual" fromto="0 0.105 0.02 0 0.105 0.25"
                size="0.05"/>
          <geom name="link2_arm_collision" class="collision" fromto="0 0.105 0.02 0 0.105 0.25"
                size="0.05"/>

          <!-- A3: DH z2 (world +y at q = 0) through o2, a2 = 0.27 m above o1. -->
          <body name="link3" pos="0 0 0.27">
            <joint name="joint3" actuatorfrcrange="-120 120" axis="0 1 0" damping="2" frictionloss="2" armature="0.15" range="-3.64774 1.30900"/>
            <inertial pos="0.0051 -0.0075 0.0465" mass="4.359"
                      fullinertia="0.020201 0.024680 0.017807 5.724e-5 0.00055662 0.00069702"/>
            <geom name="link3_elbow_visual" class="visual" fromto="0 -0.05 0 0 0.13 0"
                  size="0.06"/>
            <geom name="link3_elbow_collision" class="collision" fromto="0 -0.05 0 0 0.13 0"
                  size="0.06"/>
            <geom name="link3_head_visual" class="visual" type="box" size="0.06 0.06 0.05"
                  pos="0.03 0 0.07"/>
            <geom name="link3_head_collision" class="collision" type="box"
                  size="0.06 0.06 0.05" pos="0.03 0 0.07"/>

            <!-- A4: DH z3 (world -x at q = 0) through o3, a3 = 0.09 m above o2. -->
            <body name="link4" pos="0 0 0.09">
              <joint name="joint4" actuatorfrcrange="-40 40" axis="-1 0 0" damping="0.5" frictionloss="0.6" armature="0.03" range="-3.31613 3.31613"/>
              <inertial pos="0.1917 -0.0027 0.0015" mass="2.068"
                        fullinertia="0.0044494 0.0088269 0.010113 -0.00042492 -0.00011734 0.00013697"/>
              <geom name="link4_forearm_visual" class="visual" fromto="0.09 0 0 0.25 0 0"
                    size="0.045"/>
              <geom name="link4_forearm_collision" class="collision" fromto="0.09 0 0 0.25 0 0"
                    size="0.045"/>

              <!-- A5: DH z4 (world +y at q = 0) through o4, |d4| = 0.295 m ahead of o3. -->
              <body name="link5" pos="0.295 0 0">
                <joint name="joint5" actuatorfrcrange="-40 40" axis="0 1 0" damping="0.5" frictionloss="0.6" armature="0.03" range="-2.09440 2.09440"/>
                <inertial pos="0.0057 0.0005 0" mass="0.328"
                          fullinertia="0.00022179 0.00032115 0.00027597 -9.6e-7 0 0"/>
                <geom name="link5_wrist_visual" class="visual" fromto="0 -0.04 0 0 0.04 0"
                      size="0.038"/>
                <geom name="link5_wrist_collision" class="collision" fromto="0 -0.04 0 0 0.04 0"
                      size="0.038"/>

                <!-- A6: DH z5 (world -x at q = 0) through o5 = o4. This body's frame is
                     DH frame 6's orientation (z6 = world +x at q = 0), so the joint axis is
                     -z here and the URDF palm inertial is rotated into it. -->
                <body name="link6" quat="0 0.707106781 0 0.707106781">
                  <joint name="joint6" actuatorfrcrange="-25 25" axis="0 0 -1" damping="0.2" frictionloss="0.3" armature="0.01" range="-6.24828 6.24828"/>
                  <inertial pos="0 0 0.0598" mass="0.079"
                            fullinertia="2.2854e-5 2.3018e-5 3.5329e-5 0 0 3.2e-8"/>
                  <geom name="link6_palm_visual" class="visual" type="cylinder"
                        fromto="0 0 0.042 0 0 0.08" size="0.032" material="kuka_black"/>
                  <geom name="link6_palm_collision" class="collision" type="cylinder"
                        fromto="0 0 0.042 0 0 0.08" size="0.032"/>
                  <!-- DH frame 6: |d6| = 0.08 m ahead of o5. -->
                  <site name="flange" pos="0 0 0.08"/>

                  <!-- ATI Mini45 on the flange, frames as DH frame 6: 45 mm x 15.7 mm,
                       0.092 kg (ATI datasheet). -->
                  <body name="mini45" pos="0 0 0.08">
                    <inertial pos="0 0 0.00785" mass="0.092" diaginertia="1.353e-5 1.353e-5 2.329e-5"/>
                    <geom name="mini45_visual" class="visual" type="cylinder"
                          size="0.0225 0.00785" pos="0 0 0.00785" material="sensor_silver"/>
                    <geom name="mini45_collision" class="collision" type="cylinder"
                          size="0.0225 0.00785" pos="0 0 0.00785"/>

                    <!-- Tool side of the sensor. The force/torque sensor pair on site
                         `ft_sensor` measures what the tool subtree exchanges with the
                         sensor body: the tool's weight and every push on the tool. -->
                    <body name="tool" pos="0 0 0.0157">
                      <site name="ft_sensor"/>
                      <!-- Hand-guiding tool: mount plate, shaft and a T handle. Mass 0.3 kg
                           and its layout are estimates (the paper does not describe its tool). -->
                      <inertial pos="0 0 0.0685" mass="0.3"
                                diaginertia="8.40e-4 6.25e-4 2.80e-4"/>
                      <geom name="tool_mount_visual" class="visual" type="cylinder"
                            size="0.03 0.005" pos="0 0 0.005" material="tool_grey"/>
                      <geom name="tool_mount_collision" class="collision" type="cylinder"
                            size="0.03 0.005" pos="0 0 0.005"/>
                      <geom name="tool_shaft_visual" class="visual" fromto="0 0 0.01 0 0 0.09"
                            size="0.02" material="tool_grey"/>
                      <geom name="tool_shaft_collision" class="collision"
                            fromto="0 0 0.01 0 0 0.09" size="0.02"/>
                      <geom name="tool_handle_visual" class="visual"
                            fromto="0 -0.06 0.11 0 0.06 0.11" size="0.0175" material="kuka_black"/>
                      <geom name="tool_handle_collision" class="collision"
                            fromto="0 -0.06 0.11 0 0.06 0.11" size="0.0175"/>
                      <site name="tool_handle" pos="0 0 0.11"/>
                      <site name="tool_tip" pos="0 0 0.1275"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- The hidden inner joint servo of the KUKA controller, per axis: a PD on the joint
       position with velocity feed-forward, tau = kp (q_ref - q) + kv (q_r_dot - q_dot), where
       q_ref integrates RSI's joint velocity reference q_r_dot. Two MuJoCo actuators per joint
       share that reference (the RSI emulation writes q_r_dot to both): `actuatorN`, an
       integrated-velocity servo (its activation is q_ref, clamped to the joint range), and
       `dampingN`, a velocity servo. Their sum is the joint torque the drive produces, clamped
       by the joint's actuatorfrcrange (the motor's torque limit). ctrlrange = axis speed limits
       (KUKA datasheet, docs/sources/kr5.md); gains and torque limits are estimates (README.md). -->
  <actuator>
    <intvelocity name="actuator1" joint="joint1" kp="5000" ctrlrange="-6.54498 6.54498"
                 actrange="-2.96706 2.96706"/>
    <intvelocity name="actuator2" joint="joint2" kp="5000" ctrlrange="-5.23599 5.23599"
                 actrange="-1.74533 2.35619"/>
    <intvelocity name="actuator3" joint="joint3" kp="3000" ctrlrange="-6.54498 6.54498"
                 actrange="-3.64774 1.30900"/>
    <intvelocity name="actuator4" joint="joint4" kp="600" ctrlrange="-7.15585 7.15585"
                 actrange="-3.31613 3.31613"/>
    <intvelocity name="actuator5" joint="joint5" kp="600" ctrlrange="-7.15585 7.15585"
                 actrange="-2.09440 2.09440"/>
    <intvelocity name="actuator6" joint="joint6" kp="250" ctrlrange="-11.51917 11.51917"
                 actrange="-6.24828 6.24828"/>
    <velocity name="damping1" joint="joint1" kv="150" ctrlrange="-6.54498 6.54498"/>
    <velocity name="damping2" joint="joint2" kv="150" ctrlrange="-5.23599 5.23599"/>
    <velocity name="damping3" joint="joint3" kv="90" ctrlrange="-6.54498 6.54498"/>
    <velocity name="damping4" joint="joint4" kv="18" ctrlrange="-7.15585 7.15585"/>
    <velocity name="damping5" joint="joint5" kv="18" ctrlrange="-7.15585 7.15585"/>
    <velocity name="damping6" joint="joint6" kv="6" ctrlrange="-11.51917 11.51917"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_sensor"/>
    <torque name="ft_torque" site="ft_sensor"/>
  </sensor>

  <keyframe>
    <!-- Tool pointing down in front of the robot: q2 + q3 + q5 = pi/2. act = qpos so the
         servos hold the pose. -->
    <key name="home" qpos="0 0.2 0.3 0 1.0708 0" act="0 0.2 0.3 0 1.0708 0"
         ctrl="0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
