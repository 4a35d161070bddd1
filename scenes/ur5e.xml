<!--
  A UR5e-class 6-joint arm with a two-finger parallel gripper, written for MuJoCo 2.2.2 from
  Universal Robots' published kinematic and dynamic parameters of the UR5e (the "DH parameters
  for calculations of kinematics and dynamics" table UR publishes for its e-Series, and the UR5e
  technical specifications). Complete standalone model, included whole by scenes/ur5e_box.xml
  (<include file="ur5e.xml"/>; it holds no keyframe, for the reason scenes/panda.xml gives).
  A second robot for the arm issue: another kinematic structure than the Panda (six joints, a
  shoulder offset, two long parallel links), the same gripper conventions.

  Units: metres, kilograms, seconds, radians, newtons, newton-metres.

  KINEMATICS: UR's standard Denavit-Hartenberg table. Frame i follows from frame i-1 by
  T(i-1,i) = RotZ(theta_i) * TransZ(d_i) * TransX(a_i) * RotX(alpha_i):

      joint     a [m]     d [m]     alpha [rad]   theta
      joint1    0         0.1625    pi/2          q1
      joint2    -0.425    0         0             q2
      joint3    -0.3922   0         0             q3
      joint4    0         0.1333    pi/2          q4
      joint5    0         0.0997    -pi/2         q5
      joint6    0         0.0996    0             q6

  The body that joint i turns is frame i-1 turned by RotZ(q_i) (the hinge turns it about its
  own z axis); the next body sits at pos = (a_i, 0, d_i) with quat = RotX(alpha_i) in it. Frame 6
  is the flange (site `flange` on wrist3_link). The quaternions for alpha = +-pi/2 are written to
  full double precision so that mj_kinematics reproduces the DH product to round-off
  (tests/engine/mujoco/test_ur5e_kinematics.cpp checks 1e-9 m / 1e-9 rad). The base is turned
  by pi about the world z axis, so that at q = 0 the arm reaches along +x (UR's zero pose
  reaches along the base's -x): world <- frame 0 is RotZ(pi).

  GRIPPER: a parallel gripper on the flange with the Franka Hand's geometry (the Panda scene's
  numbers): hand capsule across the closing (y) axis, fingers on slide joints opening 0-0.04 m
  each, one capsule each, position servos kp 1000 N/m clamped to +-20 N; `tcp` 0.1034 m beyond
  the flange along its z axis, between the pads. The hand is not turned on the flange.

  LIMITS (UR5e technical specifications):
      joint range   +-2 pi for joints 1, 2, 4, 5, 6; +-pi for the elbow (joint3)
      tau_max       150 150 150 28 28 28 Nm (size-3 and size-1 joints)          (actuators)
      dq_max        3.1416 for every joint (180 deg/s)                          (custom numeric)
      ddq_max       8 8 8 15 15 15 rad/s^2: not in the datasheet; this project's choice,
                    about the Panda's and within what UR's controller allows    (custom numeric)
  stored as <numeric> fields `ur5e_dq_max` and `ur5e_ddq_max` (6 values each).

  INERTIAL PARAMETERS: masses and centres of mass of links 1-6 from UR's published table
  (3.761, 8.058, 2.846, 1.37, 1.3, 0.365 kg; centres in frame i:
  (0, -0.02561, 0.00193), (0.2125, 0, 0.11336), (0.15, 0, 0.0265), (0, -0.0018, 0.01634),
  (0, 0.0018, 0.01634), (0, 0, -0.001159)), written here in the body that carries them (frame
  i-1 turned by q_i): pos = (a_i, 0, d_i) + RotX(alpha_i) * c_i. UR does not publish inertia
  tensors in that table: the diagonal inertias below are those of solid cylinders of the link's
  mass and collision capsule (an estimate, in the body's axes). Base (welded, dynamically
  irrelevant) 4 kg; hand 0.73 kg and fingers 0.015 kg as the Panda's hand.

  JOINT DAMPING AND ARMATURE: armature 0.1 kg m^2 and damping 1 Nm s/rad on every arm joint, as
  the Panda scene (reasons there); finger joints as the Panda's.

  COLLISION GEOMETRY: capsules only, roughly the volumes of the real links (the shoulder and
  elbow housings, the upper arm tube offset 0.138 m and the forearm tube 0.007 m along the
  joint axes, as on the real arm, so that the wrist lands at d4 = 0.1333 m). Contact filtering as
  the Panda's: environment contype 1 / conaffinity 1, arm links contype 2, hand side (wrist1,
  wrist2, wrist3, hand, fingers) contype 4, conaffinity 1: the robot touches the environment and
  never itself. Geom names <body>_c<k>.

  ACTUATORS: joints 1-6 are torque motors (gear 1, ctrl in Nm, actuator1 .. actuator6); fingers
  position servos finger_actuator1/2 (ctrl = target opening in m).

  OPTIONS: timestep 0.001 s, Euler integrator.
-->
<mujoco model="ur5e">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="Euler"/>

  <custom>
    <!-- UR5e joint velocity limits (6 values, rad/s): 180 deg/s each. -->
    <numeric name="ur5e_dq_max" data="3.1416 3.1416 3.1416 3.1416 3.1416 3.1416"/>
    <!-- Joint acceleration limits (6 values, rad/s^2): this project's choice. -->
    <numeric name="ur5e_ddq_max" data="8 8 8 15 15 15"/>
  </custom>

  <default>
    <default class="ur5e">
      <joint type="hinge" axis="0 0 1" limited="true" armature="0.1" damping="1"/>
      <motor gear="1" ctrllimited="true" forcelimited="true"/>
      <geom type="capsule" contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            rgba="0.7 0.75 0.8 1"/>
      <default class="ur5e_hand_side">
        <geom contype="4" conaffinity="1" rgba="0.3 0.35 0.4 1"/>
      </default>
      <default class="ur5e_finger">
        <joint type="slide" limited="true" range="0 0.04" armature="0.1" damping="40"/>
        <geom contype="4" conaffinity="1" solref="0.01 1" rgba="0.15 0.15 0.15 1"/>
        <position kp="1000" ctrllimited="true" ctrlrange="0 0.04" forcelimited="true"
                  forcerange="-20 20"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Frame 0, turned by pi about z: the arm reaches along +x at q = 0. -->
    <body name="base" quat="0 0 0 1" childclass="ur5e">
      <inertial pos="0 0 0.04" mass="4" diaginertia="0.0061 0.0061 0.0113"/>
      <geom name="base_c0" fromto="0 0 0.02 0 0 0.07" size="0.075"/>

      <!-- joint1: a=0, d=0.1625, alpha=pi/2 -->
      <body name="shoulder_link">
        <inertial pos="0 -0.00193 0.13689" mass="3.761" diaginertia="0.0104 0.0068 0.0104"/>
        <joint name="joint1" range="-6.2832 6.2832"/>
        <geom name="shoulder_link_c0" fromto="0 0 0.09 0 0 0.17" size="0.06"/>

        <!-- joint2: a=-0.425, d=0, alpha=0 -->
        <body name="upper_arm_link" pos="0 0 0.1625"
              quat="0.7071067811865476 0.7071067811865476 0 0">
          <inertial pos="-0.2125 0 0.11336" mass="8.058" diaginertia="0.0118 0.1271 0.1271"/>
          <joint name="joint2" range="-6.2832 6.2832"/>
          <geom name="upper_arm_link_c0" fromto="0 0 0.02 0 0 0.19" size="0.06"/>
          <geom name="upper_arm_link_c1" fromto="-0.06 0 0.138 -0.37 0 0.138" size="0.054"/>

          <!-- joint3: a=-0.3922, d=0, alpha=0 -->
          <body name="forearm_link" pos="-0.425 0 0">
            <inertial pos="-0.2422 0 0.0265" mass="2.846" diaginertia="0.0023 0.0376 0.0376"/>
            <joint name="joint3" range="-3.1416 3.1416"/>
            <geom name="forearm_link_c0" fromto="0 0 0.0 0 0 0.15" size="0.055"/>
            <geom name="forearm_link_c1" fromto="-0.05 0 0.007 -0.35 0 0.007" size="0.04"/>

            <!-- joint4: a=0, d=0.1333, alpha=pi/2 -->
            <body name="wrist1_link" pos="-0.3922 0 0">
              <inertial pos="0 -0.01634 0.1315" mass="1.37" diaginertia="0.0023 0.0023 0.0014"/>
              <joint name="joint4" range="-6.2832 6.2832"/>
              <geom name="wrist1_link_c0" class="ur5e_hand_side" fromto="0 0 0.0 0 0 0.12"
                    size="0.045"/>

              <!-- joint5: a=0, d=0.0997, alpha=-pi/2 -->
              <body name="wrist2_link" pos="0 0 0.1333"
                    quat="0.7071067811865476 0.7071067811865476 0 0">
                <inertial pos="0 0.01634 0.0979" mass="1.3" diaginertia="0.0022 0.0022 0.0013"/>
                <joint name="joint5" range="-6.2832 6.2832"/>
                <geom name="wrist2_link_c0" class="ur5e_hand_side" fromto="0 0 0.04 0 0 0.11"
                      size="0.045"/>

                <!-- joint6: a=0, d=0.0996, alpha=0 -->
                <body name="wrist3_link" pos="0 0 0.0997"
                      quat="0.7071067811865476 -0.7071067811865476 0 0">
                  <inertial pos="0 0 0.098441" mass="0.365"
                            diaginertia="0.00023 0.00023 0.00037"/>
                  <joint name="joint6" range="-6.2832 6.2832"/>
                  <geom name="wrist3_link_c0" class="ur5e_hand_side" fromto="0 0 0.04 0 0 0.085"
                        size="0.045"/>
                  <!-- flange: frame 6, d = 0.0996 along z. -->
                  <site name="flange" pos="0 0 0.0996" size="0.01" rgba="1 0 0 1"/>

                  <!-- Gripper on the flange, not turned. -->
                  <body name="hand" pos="0 0 0.0996">
                    <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                    <geom name="hand_c0" class="ur5e_hand_side" fromto="0 -0.072 0.03 0 0.072 0.03"
                          size="0.03"/>
                    <site name="tcp" pos="0 0 0.1034" size="0.005" rgba="0 1 0 1"/>
                    <body name="left_finger" pos="0 0 0.0584" childclass="ur5e_finger">
                      <inertial pos="0 0.009 0.026" mass="0.015"
                                diaginertia="2.375e-06 2.375e-06 7.5e-07"/>
                      <joint name="finger_joint1" axis="0 1 0"/>
                      <geom name="left_finger_c0" fromto="0 0.009 0.008 0 0.009 0.044"
                            size="0.009"/>
                    </body>
                    <body name="right_finger" pos="0 0 0.0584" childclass="ur5e_finger">
                      <inertial pos="0 -0.009 0.026" mass="0.015"
                                diaginertia="2.375e-06 2.375e-06 7.5e-07"/>
                      <joint name="finger_joint2" axis="0 -1 0"/>
                      <geom name="right_finger_c0" fromto="0 -0.009 0.008 0 -0.009 0.044"
                            size="0.009"/>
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

  <actuator>
    <motor name="actuator1" class="ur5e" joint="joint1" ctrlrange="-150 150" forcerange="-150 150"/>
    <motor name="actuator2" class="ur5e" joint="joint2" ctrlrange="-150 150" forcerange="-150 150"/>
    <motor name="actuator3" class="ur5e" joint="joint3" ctrlrange="-150 150" forcerange="-150 150"/>
    <motor name="actuator4" class="ur5e" joint="joint4" ctrlrange="-28 28" forcerange="-28 28"/>
    <motor name="actuator5" class="ur5e" joint="joint5" ctrlrange="-28 28" forcerange="-28 28"/>
    <motor name="actuator6" class="ur5e" joint="joint6" ctrlrange="-28 28" forcerange="-28 28"/>
    <position name="finger_actuator1" class="ur5e_finger" joint="finger_joint1"/>
    <position name="finger_actuator2" class="ur5e_finger" joint="finger_joint2"/>
  </actuator>
</mujoco>
