<!--
  Standing adult (about 1.75 m) for physical human-robot interaction, MuJoCo Menagerie style.
  Sources and estimates: README.md in this folder. Attach into a robot scene with

    <asset><model name="human" file="../human/human.xml"/></asset>
    <frame name="human0_frame" pos="..." euler="..."><attach model="human" prefix="human0/"/></frame>

  The person stands at the origin, faces +x (left is +y), feet on z = 0.

  Naming rule: every geom is "<region>__<part>" (visual geoms "<region>__<part>_visual") with
  <region> a key of phri_envs.metrics.iso_ts15066.BODY_REGIONS.
  Collision bits: human collision geoms contype=2 conaffinity=1 (they touch robot geoms,
  contype=1 conaffinity=2, and never each other nor the floor, contype=4 conaffinity=0).

  Structure:
  - base (mocap): pelvis, thighs, lower legs, feet; kinematic, moved by the walking behaviour.
  - nine free segments, gravcomp="1", mass = ISO/TS 15066 Table A.3 effective mass of their
    region: hand_left/right 0.6 kg, forearm_left/right 2 kg, upper_arm_left/right 3 kg,
    torso 40 kg, neck 1.2 kg, head 4.4 kg. Body frames sit at the segment COM, world-aligned.
  - each segment <seg> has a mocap target <seg>_target at its rest pose and hangs on three
    slide joints <seg>_x, <seg>_y, <seg>_z and a ball joint <seg>_rot, all of them springs
    toward the target (the person's own limb impedance: K_limb and B = 0.05 s * K_limb;
    the ball's spring (K_limb/m, B/m) times I_w, a quarter of the harmonic mean of the
    principal inertias). MuJoCo's joint springs pull toward qpos_spring, which
    phri_envs.sim.limb_springs sets on the target before each control step's physics.
  - one smooth convex collision geom (ellipsoid or sphere) per region and segment, so a
    robot-human geom pair touches at one point: each contact point is its own spring.
  - contact solref = (-K/m_H, -2 * 0.02 * sqrt(K/m_H)) with K, m_H of the region (Table A.3),
    solimp 0.5 0.5 0.001 (constant impedance: steady under sustained pushes); priority="1"
    so these govern contacts with the robot (phri_envs.sim.contact_model, which explains
    the choice; the World re-derives solref with the reduced mass against its robot, and
    the robot files set elliptic friction cones, without which the normal stiffness would
    depend on friction).
  No <option> (the parent scene owns timestep, cone, etc.; a child option that differs from
  the parent's makes MuJoCo warn on attach). No angles are used (no euler/axisangle).
-->
<mujoco model="human">
  <default>
    <default class="human">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" material="skin"/>
      </default>
      <default class="collision">
        <!-- Human skin against robot covers: friction 0.7 is an estimate (reported skin
             friction coefficients span about 0.2 to 1.2, Derler & Gerhardt 2012). -->
        <geom contype="2" conaffinity="1" group="3" priority="1" condim="3"
              friction="0.7 0.005 0.0001" solimp="0.5 0.5 0.001 0.5 2"/>
        <!-- Per region: solref = (-K/m_H, -2 zeta sqrt(K/m_H)), zeta = 0.02,
             K and m_H from ISO/TS 15066 Table A.3 (K N/mm * 1000, m_H kg). -->
        <default class="skull_forehead">
          <geom solref="-34090.909091 -7.3854894588"/>  <!-- K 150 N/mm, 4.4 kg -->
        </default>
        <default class="face">
          <geom solref="-17045.454545 -5.2223296787"/>  <!-- K 75 N/mm, 4.4 kg -->
        </default>
        <default class="neck">
          <geom solref="-41666.666667 -8.1649658093"/>  <!-- K 50 N/mm, 1.2 kg -->
        </default>
        <default class="back_shoulders">
          <geom solref="-875 -1.1832159566"/>  <!-- K 35 N/mm, 40 kg -->
        </default>
        <default class="chest">
          <geom solref="-625 -1"/>  <!-- K 25 N/mm, 40 kg -->
        </default>
        <default class="abdomen">
          <geom solref="-250 -0.63245553203"/>  <!-- K 10 N/mm, 40 kg -->
        </default>
        <default class="pelvis">
          <geom solref="-625 -1"/>  <!-- K 25 N/mm, 40 kg -->
        </default>
        <default class="upper_arms_elbows">
          <geom solref="-10000 -4"/>  <!-- K 30 N/mm, 3 kg -->
        </default>
        <default class="lower_arms_wrists">
          <geom solref="-20000 -5.6568542495"/>  <!-- K 40 N/mm, 2 kg -->
        </default>
        <default class="hands_fingers">
          <geom solref="-125000 -14.142135624"/>  <!-- K 75 N/mm, 0.6 kg -->
        </default>
        <default class="thighs_knees">
          <geom solref="-666.66666667 -1.032795559"/>  <!-- K 50 N/mm, 75 kg -->
        </default>
        <default class="lower_legs">
          <geom solref="-800 -1.1313708499"/>  <!-- K 60 N/mm, 75 kg -->
        </default>
      </default>
      <default class="segment">
        <site group="4" size="0.01" rgba="1 0.5 0 1"/>
      </default>
      <default class="target">
        <site group="5" size="0.012" rgba="0 1 0 0.5"/>
      </default>
      <!-- The person's own impedance at each free segment (README.md): three slide
           joints and a ball joint, each a spring-damper toward the segment's target
           (qpos_spring, which phri_envs.sim.limb_springs keeps on the mocap target),
           K_limb and B = 0.05 s * K_limb. -->
      <default class="arm_spring">
        <!-- K_limb 300 N/m: postural hand stiffness of a relaxed arm (Mussa-Ivaldi, Hogan and
             Bizzi 1985); B = 0.05 s * K (Selen, Franklin and Wolpert 2009). -->
        <joint type="slide" stiffness="300" damping="15"/>
      </default>
      <default class="trunk_spring">
        <!-- K_limb 15 N/mm: braced trunk (Gardner-Morse and Stokes 2001). -->
        <joint type="slide" stiffness="15000" damping="750"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="skin" rgba="0.87 0.68 0.55 1"/>
    <material name="shirt" rgba="0.22 0.38 0.62 1"/>
    <material name="trousers" rgba="0.22 0.22 0.28 1"/>
    <material name="shoe" rgba="0.08 0.08 0.08 1"/>
  </asset>

  <worldbody>
    <!-- Walking position and legs: kinematic (mocap), moved by the walking behaviour. -->
    <body name="base" mocap="true" childclass="human">
      <site name="base" class="segment"/>
      <geom name="pelvis__pelvis" class="pelvis" type="ellipsoid" pos="0 0 0.95" size="0.11 0.18 0.08"/>
      <geom name="pelvis__pelvis_visual" class="visual" type="box" pos="0 0 0.95"
            size="0.10 0.17 0.07" material="trousers"/>
      <geom name="thighs_knees__thigh_left" class="thighs_knees" type="ellipsoid" pos="0 0.09 0.71" size="0.075 0.075 0.225"/>
      <geom name="thighs_knees__thigh_left_visual" class="visual" type="capsule"
            fromto="0 0.09 0.86 0 0.09 0.56" size="0.075" material="trousers"/>
      <geom name="thighs_knees__thigh_right" class="thighs_knees" type="ellipsoid" pos="0 -0.09 0.71" size="0.075 0.075 0.225"/>
      <geom name="thighs_knees__thigh_right_visual" class="visual" type="capsule"
            fromto="0 -0.09 0.86 0 -0.09 0.56" size="0.075" material="trousers"/>
      <geom name="lower_legs__shin_left" class="lower_legs" type="ellipsoid" pos="0 0.09 0.285" size="0.05 0.05 0.215"/>
      <geom name="lower_legs__shin_left_visual" class="visual" type="capsule"
            fromto="0 0.09 0.45 0 0.09 0.12" size="0.05" material="trousers"/>
      <geom name="lower_legs__shin_right" class="lower_legs" type="ellipsoid" pos="0 -0.09 0.285" size="0.05 0.05 0.215"/>
      <geom name="lower_legs__shin_right_visual" class="visual" type="capsule"
            fromto="0 -0.09 0.45 0 -0.09 0.12" size="0.05" material="trousers"/>
      <!-- Feet: Table A.2 has no foot region; counted as lower legs, the nearest one. -->
      <geom name="lower_legs__foot_left" class="lower_legs" type="ellipsoid" pos="0.07 0.09 0.035" size="0.14 0.05 0.035"/>
      <geom name="lower_legs__foot_left_visual" class="visual" type="box" pos="0.07 0.09 0.035"
            size="0.13 0.045 0.035" material="shoe"/>
      <geom name="lower_legs__foot_right" class="lower_legs" type="ellipsoid" pos="0.07 -0.09 0.035" size="0.14 0.05 0.035"/>
      <geom name="lower_legs__foot_right_visual" class="visual" type="box"
            pos="0.07 -0.09 0.035" size="0.13 0.045 0.035" material="shoe"/>
    </body>

    <!-- Torso: chest, back and shoulders, abdomen. Table A.3 effective mass 40 kg. -->
    <body name="torso" pos="0 0 1.24" gravcomp="1" childclass="human">
      <joint name="torso_x" class="trunk_spring" axis="1 0 0"/>
      <joint name="torso_y" class="trunk_spring" axis="0 1 0"/>
      <joint name="torso_z" class="trunk_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.164016 kg m^2; damping ratio 0.484
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="torso_rot" type="ball" stiffness="61.5059" damping="7.49801"/>
      <inertial pos="0 0 0" mass="40" diaginertia="0.975 0.808 0.433"/>
      <site name="torso_com" class="segment"/>
      <site name="shoulder_left" class="segment" pos="0 0.195 0.18"/>
      <site name="shoulder_right" class="segment" pos="0 -0.195 0.18"/>
      <geom name="chest__sternum" class="chest" type="ellipsoid" pos="0.055 0 0.08" size="0.06 0.16 0.13"/>
      <geom name="chest__sternum_visual" class="visual" type="box" pos="0.055 0 0.08"
            size="0.055 0.15 0.12" material="shirt"/>
      <geom name="back_shoulders__upper_back" class="back_shoulders" type="ellipsoid" pos="-0.05 0 0.08" size="0.055 0.16 0.13"/>
      <geom name="back_shoulders__upper_back_visual" class="visual" type="box"
            pos="-0.05 0 0.08" size="0.05 0.15 0.12" material="shirt"/>
      <geom name="back_shoulders__shoulder_left" class="back_shoulders" type="sphere"
            pos="0 0.18 0.18" size="0.055"/>
      <geom name="back_shoulders__shoulder_left_visual" class="visual" type="sphere"
            pos="0 0.18 0.18" size="0.055" material="shirt"/>
      <geom name="back_shoulders__shoulder_right" class="back_shoulders" type="sphere"
            pos="0 -0.18 0.18" size="0.055"/>
      <geom name="back_shoulders__shoulder_right_visual" class="visual" type="sphere"
            pos="0 -0.18 0.18" size="0.055" material="shirt"/>
      <geom name="abdomen__belly" class="abdomen" type="ellipsoid" pos="0.05 0 -0.13" size="0.055 0.15 0.10"/>
      <geom name="abdomen__belly_visual" class="visual" type="box" pos="0.05 0 -0.13"
            size="0.05 0.14 0.09" material="shirt"/>
      <geom name="back_shoulders__lower_back" class="back_shoulders" type="ellipsoid" pos="-0.05 0 -0.13" size="0.055 0.15 0.10"/>
      <geom name="back_shoulders__lower_back_visual" class="visual" type="box"
            pos="-0.05 0 -0.13" size="0.05 0.14 0.09" material="shirt"/>
    </body>

    <!-- Neck: its own segment so its mass is Table A.3's 1.2 kg. -->
    <body name="neck" pos="0 0 1.49" gravcomp="1" childclass="human">
      <joint name="neck_x" class="trunk_spring" axis="1 0 0"/>
      <joint name="neck_y" class="trunk_spring" axis="0 1 0"/>
      <joint name="neck_z" class="trunk_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.000375 kg m^2; damping ratio 2.8
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="neck_rot" type="ball" stiffness="4.6875" damping="0.46875"/>
      <inertial pos="0 0 0" mass="1.2" diaginertia="0.0015 0.0015 0.0015"/>
      <site name="neck_com" class="segment"/>
      <geom name="neck__neck" class="neck" type="ellipsoid" size="0.05 0.05 0.07"/>
      <geom name="neck__neck_visual" class="visual" type="capsule" fromto="0 0 -0.02 0 0 0.02"
            size="0.05"/>
    </body>

    <!-- Head: skull/forehead and face (Table A.3: 4.4 kg). -->
    <body name="head" pos="0.01 0 1.64" gravcomp="1" childclass="human">
      <joint name="head_x" class="trunk_spring" axis="1 0 0"/>
      <joint name="head_y" class="trunk_spring" axis="0 1 0"/>
      <joint name="head_z" class="trunk_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.0044 kg m^2; damping ratio 1.46
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="head_rot" type="ball" stiffness="15" damping="1.5"/>
      <inertial pos="0 0 0" mass="4.4" diaginertia="0.0176 0.0176 0.0176"/>
      <site name="head_com" class="segment"/>
      <geom name="skull_forehead__skull" class="skull_forehead" type="sphere"
            pos="-0.015 0 0.01" size="0.095"/>
      <geom name="skull_forehead__skull_visual" class="visual" type="sphere"
            pos="-0.015 0 0.01" size="0.095"/>
      <geom name="skull_forehead__forehead" class="skull_forehead" type="ellipsoid" pos="0.05 0 0.05" size="0.035 0.08 0.035"/>
      <geom name="skull_forehead__forehead_visual" class="visual" type="capsule"
            fromto="0.05 -0.045 0.05 0.05 0.045 0.05" size="0.035"/>
      <geom name="face__face" class="face" type="ellipsoid" pos="0.055 0 -0.055" size="0.035 0.06 0.065"/>
      <geom name="face__face_visual" class="visual" type="box" pos="0.055 0 -0.055"
            size="0.03 0.055 0.06"/>
    </body>

    <!-- Left arm (+y). Rest pose: upper arm hanging, elbow at 90 deg, forearm and hand
         forward, hand neutral (thumb up, palm facing the body's midline, -y). -->
    <body name="upper_arm_left" pos="0 0.195 1.28" gravcomp="1" childclass="human">
      <joint name="upper_arm_left_x" class="arm_spring" axis="1 0 0"/>
      <joint name="upper_arm_left_y" class="arm_spring" axis="0 1 0"/>
      <joint name="upper_arm_left_z" class="arm_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.00184215 kg m^2; damping ratio 0.25
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="upper_arm_left_rot" type="ball" stiffness="0.184215" damping="0.0353278"/>
      <inertial pos="0 0 0" mass="3" diaginertia="0.0271 0.0271 0.0030"/>
      <site name="upper_arm_left_com" class="segment"/>
      <site name="elbow_left" class="segment" pos="0 0 -0.18"/>
      <geom name="upper_arms_elbows__upper_arm_left" class="upper_arms_elbows" type="ellipsoid" pos="0 0 -0.02" size="0.045 0.045 0.205"/>
      <geom name="upper_arms_elbows__upper_arm_left_visual" class="visual" type="capsule"
            fromto="0 0 0.14 0 0 -0.18" size="0.045" material="shirt"/>
    </body>
    <body name="forearm_left" pos="0.125 0.195 1.10" gravcomp="1" childclass="human">
      <joint name="forearm_left_x" class="arm_spring" axis="1 0 0"/>
      <joint name="forearm_left_y" class="arm_spring" axis="0 1 0"/>
      <joint name="forearm_left_z" class="arm_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.000940541 kg m^2; damping ratio 0.306
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="forearm_left_rot" type="ball" stiffness="0.141081" damping="0.024773"/>
      <inertial pos="0 0 0" mass="2" diaginertia="0.0016 0.0116 0.0116"/>
      <site name="forearm_left_com" class="segment"/>
      <site name="wrist_left" class="segment" pos="0.13 0 0"/>
      <!-- Collision ellipsoid stops short of the palm (ends at the wrist, x = 0.245 m), so
           palm contacts stay hand contacts; the visual capsule runs on into the hand. -->
      <geom name="lower_arms_wrists__forearm_left" class="lower_arms_wrists" type="ellipsoid" pos="0 0 0" size="0.12 0.035 0.035"/>
      <geom name="lower_arms_wrists__forearm_left_visual" class="visual" type="capsule"
            fromto="-0.085 0 0 0.105 0 0" size="0.035"/>
    </body>
    <body name="hand_left" pos="0.35 0.195 1.10" gravcomp="1" childclass="human">
      <joint name="hand_left_x" class="arm_spring" axis="1 0 0"/>
      <joint name="hand_left_y" class="arm_spring" axis="0 1 0"/>
      <joint name="hand_left_z" class="arm_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.000219306 kg m^2; damping ratio 0.559
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="hand_left_rot" type="ball" stiffness="0.109653" damping="0.0173651"/>
      <!-- COM at the centre of the hand (palm and fingers), where its collision geom is
           centred: a strike on the hand's face then pushes through the COM. -->
      <inertial pos="0 0 0" mass="0.6" diaginertia="0.00041 0.0022 0.0019"/>
      <site name="hand_left_com" class="segment"/>
      <site name="hand_left_palm" class="segment" pos="0 -0.02 0"/>
      <geom name="hands_fingers__hand_left" class="hands_fingers" type="ellipsoid" pos="0 0 0" size="0.095 0.02 0.045"/>
      <geom name="hands_fingers__palm_left_visual" class="visual" type="box"
            size="0.0525 0.015 0.0425" pos="-0.0425 0 0"/>
      <geom name="hands_fingers__fingers_left_visual" class="visual" type="box"
            pos="0.0525 0 0" size="0.0425 0.01 0.038"/>
      <geom name="hands_fingers__thumb_left_visual" class="visual" type="capsule"
            fromto="-0.0675 0 0.045 -0.0125 0 0.06" size="0.011"/>
    </body>

    <!-- Right arm (-y), mirror image of the left one. -->
    <body name="upper_arm_right" pos="0 -0.195 1.28" gravcomp="1" childclass="human">
      <joint name="upper_arm_right_x" class="arm_spring" axis="1 0 0"/>
      <joint name="upper_arm_right_y" class="arm_spring" axis="0 1 0"/>
      <joint name="upper_arm_right_z" class="arm_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.00184215 kg m^2; damping ratio 0.25
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="upper_arm_right_rot" type="ball" stiffness="0.184215" damping="0.0353278"/>
      <inertial pos="0 0 0" mass="3" diaginertia="0.0271 0.0271 0.0030"/>
      <site name="upper_arm_right_com" class="segment"/>
      <site name="elbow_right" class="segment" pos="0 0 -0.18"/>
      <geom name="upper_arms_elbows__upper_arm_right" class="upper_arms_elbows" type="ellipsoid" pos="0 0 -0.02" size="0.045 0.045 0.205"/>
      <geom name="upper_arms_elbows__upper_arm_right_visual" class="visual" type="capsule"
            fromto="0 0 0.14 0 0 -0.18" size="0.045" material="shirt"/>
    </body>
    <body name="forearm_right" pos="0.125 -0.195 1.10" gravcomp="1" childclass="human">
      <joint name="forearm_right_x" class="arm_spring" axis="1 0 0"/>
      <joint name="forearm_right_y" class="arm_spring" axis="0 1 0"/>
      <joint name="forearm_right_z" class="arm_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.000940541 kg m^2; damping ratio 0.306
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="forearm_right_rot" type="ball" stiffness="0.141081" damping="0.024773"/>
      <inertial pos="0 0 0" mass="2" diaginertia="0.0016 0.0116 0.0116"/>
      <site name="forearm_right_com" class="segment"/>
      <site name="wrist_right" class="segment" pos="0.13 0 0"/>
      <!-- Collision ellipsoid stops short of the palm (ends at the wrist, x = 0.245 m), so
           palm contacts stay hand contacts; the visual capsule runs on into the hand. -->
      <geom name="lower_arms_wrists__forearm_right" class="lower_arms_wrists" type="ellipsoid" pos="0 0 0" size="0.12 0.035 0.035"/>
      <geom name="lower_arms_wrists__forearm_right_visual" class="visual" type="capsule"
            fromto="-0.085 0 0 0.105 0 0" size="0.035"/>
    </body>
    <body name="hand_right" pos="0.35 -0.195 1.10" gravcomp="1" childclass="human">
      <joint name="hand_right_x" class="arm_spring" axis="1 0 0"/>
      <joint name="hand_right_y" class="arm_spring" axis="0 1 0"/>
      <joint name="hand_right_z" class="arm_spring" axis="0 0 1"/>
      <!-- rotation: stiffness (K_limb / m) I_w, I_w = 0.000219306 kg m^2; damping ratio 0.559
           (the translation's) about the axis of largest inertia (README.md) -->
      <joint name="hand_right_rot" type="ball" stiffness="0.109653" damping="0.0173651"/>
      <!-- COM at the centre of the hand (palm and fingers), where its collision geom is
           centred: a strike on the hand's face then pushes through the COM. -->
      <inertial pos="0 0 0" mass="0.6" diaginertia="0.00041 0.0022 0.0019"/>
      <site name="hand_right_com" class="segment"/>
      <site name="hand_right_palm" class="segment" pos="0 0.02 0"/>
      <geom name="hands_fingers__hand_right" class="hands_fingers" type="ellipsoid" pos="0 0 0" size="0.095 0.02 0.045"/>
      <geom name="hands_fingers__palm_right_visual" class="visual" type="box"
            size="0.0525 0.015 0.0425" pos="-0.0425 0 0"/>
      <geom name="hands_fingers__fingers_right_visual" class="visual" type="box"
            pos="0.0525 0 0" size="0.0425 0.01 0.038"/>
      <geom name="hands_fingers__thumb_right_visual" class="visual" type="capsule"
            fromto="-0.0675 0 0.045 -0.0125 0 0.06" size="0.011"/>
    </body>

    <!-- Mocap targets at the rest pose of each segment (no geoms: a site marks each). -->
    <body name="torso_target" mocap="true" pos="0 0 1.24" childclass="human">
      <site name="torso_target" class="target"/>
    </body>
    <body name="neck_target" mocap="true" pos="0 0 1.49" childclass="human">
      <site name="neck_target" class="target"/>
    </body>
    <body name="head_target" mocap="true" pos="0.01 0 1.64" childclass="human">
      <site name="head_target" class="target"/>
    </body>
    <body name="upper_arm_left_target" mocap="true" pos="0 0.195 1.28" childclass="human">
      <site name="upper_arm_left_target" class="target"/>
    </body>
    <body name="forearm_left_target" mocap="true" pos="0.125 0.195 1.10" childclass="human">
      <site name="forearm_left_target" class="target"/>
    </body>
    <body name="hand_left_target" mocap="true" pos="0.35 0.195 1.10" childclass="human">
      <site name="hand_left_target" class="target"/>
    </body>
    <body name="upper_arm_right_target" mocap="true" pos="0 -0.195 1.28" childclass="human">
      <site name="upper_arm_right_target" class="target"/>
    </body>
    <body name="forearm_right_target" mocap="true" pos="0.125 -0.195 1.10" childclass="human">
      <site name="forearm_right_target" class="target"/>
    </body>
    <body name="hand_right_target" mocap="true" pos="0.35 -0.195 1.10" childclass="human">
      <site name="hand_right_target" class="target"/>
    </body>
  </worldbody>

</mujoco>
