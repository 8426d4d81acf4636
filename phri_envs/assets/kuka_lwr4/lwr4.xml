<!--
  KUKA LWR4 (LWR IV+), torque controlled through the Fast Research Interface (robot only).

  Kinematics: the public kuka_lwr URDF/xacro descriptions (docs/sources/lwr4.md): base to A2 0.3105 m,
  A2 to A4 0.40 m, A4 to A6 0.39 m, A6 to flange 0.078 m, all a = 0. Every body frame sits on
  its joint axis at the joint origin of that description and is aligned with the world at
  q = 0 (the arm stands straight up); joint axes and signs are the description's:
  A1 +z, A2 -y, A3 +z, A4 +y, A5 +z, A6 -y, A7 +z.
  Masses and centres of mass: identified by C. Gaz et al. (ICRA 2016), docs/sources/lwr4.md. Their COMs
  are given in standard-DH link frames (README.md, "Mass properties"); each one is moved here
  into this file's body frame, unchanged in space. Inertias are NOT identified values: they
  are derived from the link geometry (uniform solid cylinders and a sphere at those masses,
  formulas in README.md).
  Everything else (damping, Coulomb friction, armature, tool) is an estimate: see README.md.
-->
<mujoco model="kuka_lwr4">
  <compiler angle="radian" autolimits="true"/>
  <!-- Elliptic friction cones: with pyramidal ones the normal stiffness of a soft contact
       depends on friction (phri_envs/sim/contact_model.py). -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic"/>

  <default>
    <default class="lwr4">
      <!-- Joint stops: stiffer than MuJoCo's default (20 ms), as the robot's software limits
           stop it within a few degrees (estimate). -->
      <joint solreflimit="0.005 1"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"
              material="kuka_orange"/>
      </default>
      <!-- Collision bits: robot contype 1 / conaffinity 2 touches humans (2/1) only: no
           self-collision, nothing against the environment (4/0). Contact softness comes
           from the human geoms (their ISO/TS 15066 region, priority 1). -->
      <default class="collision">
        <geom type="capsule" contype="1" conaffinity="2" group="3" density="0"
              rgba="0.9 0.4 0.1 0.3"/>
      </default>
      <site group="4" size="0.005" rgba="0.1 0.8 0.1 1"/>
    </default>
  </default>

  <asset>
    <material name="kuka_orange" rgba="0.95 0.45 0.05 1"/>
    <material name="kuka_grey" rgba="0.55 0.56 0.58 1"/>
    <material name="kuka_black" rgba="0.12 0.12 0.12 1"/>
    <material name="tool_grey" rgba="0.35 0.37 0.40 1"/>
  </asset>

  <!-- Joint speed limits (rad/s) of joint1 ... joint7: 110, 110, 128, 128, 204, 184, 184 deg/s
       (public kuka_lwr description, docs/sources/lwr4.md). MuJoCo has no velocity limit; the FRI
       emulation reads this. -->
  <custom>
    <numeric name="joint_max_speed_rad_s"
             data="1.9198621771937625 1.9198621771937625 2.234021442552742 2.234021442552742
                   3.5604716740684323 3.2114058236695664 3.2114058236695664"/>
  </custom>

  <worldbody>
    <!-- Base plate and A1 housing, bolted to the world (no dynamics). -->
    <body name="base" childclass="lwr4">
      <geom name="base_visual" class="visual" type="cylinder" size="0.07 0.055"
            pos="0 0 0.055" material="kuka_black"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.07 0.055"
            pos="0 0 0.055"/>

      <!-- Per joint (estimates, no public identification; README.md): viscous damping
           (N m s/rad), Coulomb friction (N m), armature = rotor inertia reflected through the
           gear as the FRI torque loop leaves it (kg m^2). Ranges: docs/sources/lwr4.md. -->
      <!-- A1: world +z, 0.11 m above the base plate. -->
      <body name="link1" pos="0 0 0.11">
        <joint name="joint1" axis="0 0 1" range="-2.9670597283903604 2.9670597283903604"
               damping="0.5" frictionloss="0.2" armature="0.2"
               actuatorfrcrange="-176 176"/>
        <site name="joint1_torque_site"/>
        <inertial pos="-0.0216 0.0377 0.2105" mass="4.1948"
                  diaginertia="0.019191297 0.019191297 0.01027726"/>
        <geom name="link1_visual" class="visual" fromto="0 0 0 0 0.06 0.2005" size="0.07"/>
        <geom name="link1_collision" class="collision" fromto="0 0 0 0 0.06 0.2005"
              size="0.07"/>

        <!-- A2: world -y at q = 0, 0.3105 m above the base plate. -->
        <body name="link2" pos="0 0 0.2005">
          <joint name="joint2" axis="0 -1 0" range="-2.0943951023931953 2.0943951023931953"
                 damping="0.5" frictionloss="0.2" armature="0.2"
                 actuatorfrcrange="-176 176"/>
          <site name="joint2_torque_site" quat="0.7071067811865476 0.7071067811865476 0 0"/>
          <inertial pos="0.0003 -0.0041 0.0824" mass="4.2997"
                    diaginertia="0.019599466 0.019599466 0.010534265"/>
          <geom name="link2_visual" class="visual" fromto="0 -0.06 0 0 0 0.2" size="0.07"/>
          <geom name="link2_collision" class="collision" fromto="0 -0.06 0 0 0 0.2"
                size="0.07"/>

          <!-- A3: world +z, 0.2 m above A2. -->
          <body name="link3" pos="0 0 0.2">
            <joint name="joint3" axis="0 0 1" range="-2.9670597283903604 2.9670597283903604"
                   damping="0.3" frictionloss="0.15" armature="0.1"
                   actuatorfrcrange="-100 100"/>
            <site name="joint3_torque_site"/>
            <inertial pos="0.0003 -0.0001 0.0863" mass="3.6585"
                      diaginertia="0.016059291 0.016059291 0.0077285813"/>
            <geom name="link3_visual" class="visual" fromto="0 0 0 0 -0.06 0.2" size="0.065"/>
            <geom name="link3_collision" class="collision" fromto="0 0 0 0 -0.06 0.2"
                  size="0.065"/>

            <!-- A4 (elbow): world +y at q = 0, 0.40 m above A2. -->
            <body name="link4" pos="0 0 0.2">
              <joint name="joint4" axis="0 1 0" range="-2.0943951023931953 2.0943951023931953"
                     damping="0.3" frictionloss="0.15" armature="0.1"
                     actuatorfrcrange="-100 100"/>
              <site name="joint4_torque_site"
                    quat="0.7071067811865476 -0.7071067811865476 0 0"/>
              <inertial pos="-0.0015 0 0.1486" mass="2.3847"
                        diaginertia="0.010467839 0.010467839 0.0050376788"/>
              <geom name="link4_visual" class="visual" fromto="0 0.06 0 0 0 0.2"
                    size="0.065"/>
              <geom name="link4_collision" class="collision" fromto="0 0.06 0 0 0 0.2"
                    size="0.065"/>

              <!-- A5: world +z, 0.2 m above A4. -->
              <body name="link5" pos="0 0 0.2">
                <joint name="joint5" axis="0 0 1"
                       range="-2.9670597283903604 2.9670597283903604"
                       damping="0.2" frictionloss="0.1" armature="0.1"
                       actuatorfrcrange="-100 100"/>
                <site name="joint5_torque_site"/>
                <inertial pos="-0.0004 0.0101 0.1346" mass="1.7036"
                          diaginertia="0.0066582367 0.0066582367 0.00306648"/>
                <geom name="link5_visual" class="visual" fromto="0 0 0 0 0.03 0.19"
                      size="0.06"/>
                <geom name="link5_collision" class="collision" fromto="0 0 0 0 0.03 0.19"
                      size="0.06"/>

                <!-- A6 (wrist centre): world -y at q = 0, 0.39 m above A4. -->
                <body name="link6" pos="0 0 0.19">
                  <joint name="joint6" axis="0 -1 0"
                         range="-2.0943951023931953 2.0943951023931953"
                         damping="0.1" frictionloss="0.05" armature="0.04"
                         actuatorfrcrange="-38 38"/>
                  <site name="joint6_torque_site"
                        quat="0.7071067811865476 0.7071067811865476 0 0"/>
                  <inertial pos="0.0021 0.0586 -0.0448" mass="0.4001"
                            diaginertia="0.000676169 0.000676169 0.000676169"/>
                  <geom name="link6_visual" class="visual" type="sphere" size="0.065"
                        material="kuka_grey"/>
                  <geom name="link6_collision" class="collision" type="sphere" size="0.065"/>

                  <!-- A7: world +z, at the flange, 0.078 m above A6. -->
                  <body name="link7" pos="0 0 0.078">
                    <joint name="joint7" axis="0 0 1"
                           range="-2.9670597283903604 2.9670597283903604"
                           damping="0.1" frictionloss="0.05" armature="0.04"
                           actuatorfrcrange="-38 38"/>
                    <site name="joint7_torque_site"/>
                    <inertial pos="-0.0005 0.0015 -0.0064" mass="0.6501"
                              diaginertia="0.00029389938 0.00029389938 0.00052008"/>
                    <geom name="link7_visual" class="visual" type="cylinder"
                          size="0.04 0.0125" pos="0 0 -0.0125" material="kuka_black"/>
                    <geom name="link7_collision" class="collision" type="cylinder"
                          size="0.04 0.0125" pos="0 0 -0.0125"/>
                    <!-- Flange frame: z along A7, outward; x, y as the world's at q = 0. -->
                    <site name="flange"/>

                    <!-- Handle tool on the flange, frame = flange: a 0.1 m x 0.05 m cylinder
                         of 0.2 kg (estimate; the paper does not describe its tool). -->
                    <body name="tool">
                      <inertial pos="0 0 0.05" mass="0.2"
                                diaginertia="0.00019791667 0.00019791667 6.25e-05"/>
                      <geom name="tool_visual" class="visual" type="cylinder"
                            size="0.025 0.05" pos="0 0 0.05" material="tool_grey"/>
                      <geom name="tool_collision" class="collision" type="cylinder"
                            size="0.025 0.05" pos="0 0 0.05"/>
                      <site name="tool_tip" pos="0 0 0.1"/>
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

  <!-- FRI joint torque commands: direct joint torques, limits = max torques (docs/sources/lwr4.md,
       N m). No hidden gravity compensation. -->
  <actuator>
    <motor name="actuator1" joint="joint1" gear="1" ctrlrange="-176 176" forcerange="-176 176"/>
    <motor name="actuator2" joint="joint2" gear="1" ctrlrange="-176 176" forcerange="-176 176"/>
    <motor name="actuator3" joint="joint3" gear="1" ctrlrange="-100 100" forcerange="-100 100"/>
    <motor name="actuator4" joint="joint4" gear="1" ctrlrange="-100 100" forcerange="-100 100"/>
    <motor name="actuator5" joint="joint5" gear="1" ctrlrange="-100 100" forcerange="-100 100"/>
    <motor name="actuator6" joint="joint6" gear="1" ctrlrange="-38 38" forcerange="-38 38"/>
    <motor name="actuator7" joint="joint7" gear="1" ctrlrange="-38 38" forcerange="-38 38"/>
  </actuator>

  <!-- Joint torque sensors (strain gauges at each joint output): the torque the parent link
       exerts on the child subtree, in the site frame whose z axis is the joint axis; z is the
       measured joint torque tau_J = tau_motor - armature q_ddot - damping q_dot - friction
       (README.md, "Sensors"). -->
  <sensor>
    <torque name="joint1_torque" site="joint1_torque_site"/>
    <torque name="joint2_torque" site="joint2_torque_site"/>
    <torque name="joint3_torque" site="joint3_torque_site"/>
    <torque name="joint4_torque" site="joint4_torque_site"/>
    <torque name="joint5_torque" site="joint5_torque_site"/>
    <torque name="joint6_torque" site="joint6_torque_site"/>
    <torque name="joint7_torque" site="joint7_torque_site"/>
  </sensor>

  <keyframe>
    <!-- Bent working pose facing +x (toward the humans of scene.xml): upper arm tilted 0.5
         rad forward, elbow 1.5 rad, wrist 1.1 rad, so the flange points down 0.55 m ahead of
         and 0.42 m above the base plate. -->
    <key name="home" qpos="0 -0.5 0 1.5 0 -1.1 0"/>
  </keyframe>
</mujoco>
