<!--
  Franka Emika Panda arm with the Franka Hand, written for MuJoCo 2.2.2 from Franka's published
  parameters. Complete standalone model; scenes/panda_box.xml pulls it in with
  <include file="panda.xml"/> (MuJoCo 2.2 splices the children of this file's <mujoco> root in
  place of the include element, so this file must not be included twice and holds no keyframe:
  a keyframe's qpos length must equal the nq of the model that includes it).

  Units: metres, kilograms, seconds, radians (compiler angle="radian"), newtons, newton-metres.

  KINEMATICS: Franka's modified Denavit-Hartenberg table (Craig convention). Frame i follows from
  frame i-1 by  T(i-1,i) = RotX(alpha_i) * TransX(a_i) * RotZ(theta_i) * TransZ(d_i):

      frame    a [m]    d [m]    alpha [rad]   theta
      joint1   0        0.333    0             q1
      joint2   0        0        -pi/2         q2
      joint3   0        0.316    pi/2          q3
      joint4   0.0825   0        pi/2          q4
      joint5   -0.0825  0.384    -pi/2         q5
      joint6   0        0        pi/2          q6
      joint7   0.088    0        pi/2          q7
      flange   0        0.107    0             0

  Body linkI is frame I. Since RotZ(theta) and TransZ(d) commute, the fixed part of each row is
  pos = RotX(alpha) * (a, 0, d) = (a, -d sin(alpha), d cos(alpha)) and quat = RotX(alpha), and the
  hinge jointI turns the body about its own z axis; qpos = 0 is theta = 0. The quaternions for
  alpha = +-pi/2 are written to full double precision, (cos(pi/4), +-sin(pi/4), 0, 0) =
  (0.7071067811865476, +-0.7071067811865476, 0, 0), so that mj_kinematics reproduces the DH forward
  kinematics to round-off (tests/engine/test_scenes.cpp checks 1e-9 m / 1e-9 rad). link0 is the
  robot base frame; it sits at the origin of whatever body includes this file (the world).

  SITES: `flange` is the flange frame (on link7, 0.107 m along z7, same orientation as link7).
  The hand is mounted on the flange turned by -pi/4 about the flange z axis, as on the real robot.
  `tcp` is Franka's default end-effector frame: 0.1034 m beyond the flange along the flange z axis,
  with the hand's orientation, i.e.  T_tcp = T_flange * RotZ(-pi/4) * TransZ(0.1034)
  (Franka Desk's default F_T_EE; the hand's y axis is the direction in which the fingers close).

  LIMITS (Franka datasheet):
      q_min   = -2.8973 -1.7628 -2.8973 -3.0718 -2.8973 -0.0175 -2.8973 rad   (joint range)
      q_max   =  2.8973  1.7628  2.8973 -0.0698  2.8973  3.7525  2.8973 rad   (joint range)
      tau_max =  87 87 87 87 12 12 12 Nm                                      (actuators)
      dq_max  =  2.1750 2.1750 2.1750 2.1750 2.6100 2.6100 2.6100 rad/s       (custom numeric)
      ddq_max =  15 7.5 10 12.5 15 20 20 rad/s^2                              (custom numeric)
  MJCF has no velocity or acceleration limit, so the last two are stored as <numeric> fields
  `panda_dq_max` and `panda_ddq_max` (7 values each) for the engine's trajectory timing.

  ACTUATORS: joints 1-7 are driven by torque motors (gear 1, ctrl = joint torque in Nm, ctrlrange
  and forcerange +-87 Nm for joints 1-4 and +-12 Nm for joints 5-7). The joint impedance law and
  gravity compensation are the engine's job, exactly as with the real robot's torque interface;
  with ctrl = 0 the arm falls under gravity. Actuator names: actuator1 ... actuator7.
  The fingers each have a position servo (finger_actuator1, finger_actuator2): ctrl is the
  finger's target opening in m (0 = closed, 0.04 = fully open), stiffness kp = 1000 N/m, force
  clamped to +-20 N. To grasp, command ctrl = 0: on a 5 cm box each finger stops at 0.025 m
  with a position error of 0.025 m, so both servos saturate and squeeze with 20 N each (the real
  hand holds 70 N continuous in total); with friction 1 that carries 40 N, far more than a light
  box's weight. The two fingers are independent (no coupling equality): an off-centre box is
  pushed by the first finger until the second one closes on it.

  INERTIAL PARAMETERS of links 1-7: the dynamic identification of
    C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the
    Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based
    Optimization", IEEE Robotics and Automation Letters 4(4), 2019, pp. 4147-4154,
  with the parameter set the authors published with the paper (the same numbers are distributed
  as the <inertial> elements of Franka's franka_description URDF). COM positions are in the link
  (DH) frame; the inertia tensors are about the COM, in axes parallel to the link frame (MJCF
  fullinertia order: Ixx Iyy Izz Ixy Ixz Iyz). All seven are positive definite and satisfy the
  triangle inequality (smallest margin: link2, lambda1 + lambda2 - lambda3 = 1.7e-6 kg m^2).
  link0 (fixed to the world, dynamically irrelevant) and the hand and fingers are not identified
  by Gaz et al.: they carry franka_description's nominal values (hand 0.73 kg, fingers 0.015 kg
  each).

  JOINT DAMPING AND ARMATURE: every arm joint has armature 0.1 kg m^2 (a reflected rotor inertia
  added to the diagonal of the mass matrix) and viscous damping 1 Nm s/rad. The armature keeps the
  light wrist (joints 5-7) from being stiff to integrate: joint7 with the hand has only about
  0.007 kg m^2 about its axis, so an impedance of 250 Nm/rad gives omega = sqrt(K / I) = 190 rad/s
  (omega dt = 0.38 at 2 ms, before the explicit impedance damping adds its share); with the
  armature omega = 48 rad/s.
  The damping is small next to the impedance law's own damping; MuJoCo's Euler integrator treats
  joint damping implicitly, so it never destabilises. Finger joints: armature 0.1 kg, damping
  40 N s/m (finger servo overdamped: damping ratio 40 / (2 sqrt(1000 * 0.115)) = 1.9, time
  constant 40 / 1000 = 0.04 s; closing speed at most 20 N / 40 N s/m = 0.5 m/s, which keeps the
  impact on the box at about 3.6 mm of transient penetration). The finger armature is
  deliberately large: MuJoCo's soft contacts scale with the effective mass, and 0.1 kg keeps a
  20 N squeeze at about 1 mm of finger-box penetration instead of 4 mm.

  GRASP CONTACTS: finger geoms use solref = (0.01, 1) (stiffer than the default 0.02; MuJoCo
  averages the two geoms' solref). Tested (throwaway program, panda_box.xml, elliptic cone with
  impratio 10 as set there): a 0.2 kg box held at the home pose with both finger servos at
  ctrl = 0 sits 0.9 mm deep in each finger and slips about 0.2 mm/s while the arm moves; with
  the default pyramidal cone and finger armature 0.01 it slipped 9 mm/s. A top-down grasp of the
  box resting at (0.5, 0, 0.03) (tcp at z = 0.035, close, lift by 0.14 m under joint impedance
  with gravity compensation) carries the box up with the hand, no warnings.

  COLLISION GEOMETRY: capsules only, roughly the volumes of the real links (loosely after the
  capsule collision model of franka_description; no meshes). Contact filtering (contype /
  conaffinity bits):
      bit 1 (value 1): environment (table, box): contype 1, conaffinity 1
      bit 2 (value 2): arm links 0-4:            contype 2, conaffinity 1
      bit 3 (value 4): hand side (link5, link6, link7, hand, left_finger, right_finger):
                                                 contype 4, conaffinity 1
  so the robot touches the environment and never itself (no self-collision), and both fingers may
  close onto each other. The hand-side geoms are the robot primitives the contact measurement
  model and the distance kernel read: every geom of bodies link5, link6, link7, hand, left_finger,
  right_finger, named <body>_c<k>:
      link5_c0, link5_c1, link6_c0, link7_c0, hand_c0, left_finger_c0, right_finger_c0.
  There are no visual-only geoms: the collision capsules are drawn as they are.

  OPTIONS: timestep 0.001 s (the Panda's 1 kHz control rate), Euler integrator (semi-implicit;
  joint damping implicit). MuJoCo 2.2 has Euler, RK4 and implicit; there is no implicitfast.
-->
<mujoco model="panda">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="Euler"/>

  <custom>
    <!-- Franka datasheet joint velocity limits (7 values, rad/s). -->
    <numeric name="panda_dq_max" data="2.1750 2.1750 2.1750 2.1750 2.6100 2.6100 2.6100"/>
    <!-- Franka datasheet joint acceleration limits (7 values, rad/s^2). -->
    <numeric name="panda_ddq_max" data="15 7.5 10 12.5 15 20 20"/>
  </custom>

  <default>
    <default class="panda">
      <joint type="hinge" axis="0 0 1" limited="true" armature="0.1" damping="1"/>
      <motor gear="1" ctrllimited="true" forcelimited="true"/>
      <!-- Arm links 0-4: touch the environment only. -->
      <geom type="capsule" contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            rgba="0.95 0.95 0.95 1"/>
      <default class="panda_hand_side">
        <!-- link5, link6, link7, hand and fingers: touch the environment only. -->
        <geom contype="4" conaffinity="1" rgba="0.3 0.3 0.3 1"/>
      </default>
      <default class="panda_finger">
        <joint type="slide" limited="true" range="0 0.04" armature="0.1" damping="40"/>
        <geom contype="4" conaffinity="1" solref="0.01 1" rgba="0.15 0.15 0.15 1"/>
        <position kp="1000" ctrllimited="true" ctrlrange="0 0.04" forcelimited="true"
                  forcerange="-20 20"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Robot base; no joint, so it is welded to its parent (the world). -->
    <body name="link0" childclass="panda">
      <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769"
                fullinertia="0.00315 0.00388 0.004285 8.2904e-07 0.00015 8.2299e-06"/>
      <geom name="link0_c0" fromto="-0.05 0 0.075 0 0 0.075" size="0.075"/>

      <!-- joint1: a=0, d=0.333, alpha=0 -->
      <body name="link1" pos="0 0 0.333">
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684"
                  fullinertia="0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"/>
        <joint name="joint1" range="-2.8973 2.8973"/>
        <geom name="link1_c0" fromto="0 0 -0.19 0 0 -0.06" size="0.06"/>

        <!-- joint2: a=0, d=0, alpha=-pi/2 -->
        <body name="link2" quat="0.7071067811865476 -0.7071067811865476 0 0">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926"
                    fullinertia="0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          <geom name="link2_c0" fromto="0 0 -0.06 0 0 0.06" size="0.06"/>

          <!-- joint3: a=0, d=0.316, alpha=pi/2: pos = (0, -0.316, 0) -->
          <body name="link3" pos="0 -0.316 0" quat="0.7071067811865476 0.7071067811865476 0 0">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604"
                      fullinertia="0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"/>
            <joint name="joint3" range="-2.8973 2.8973"/>
            <geom name="link3_c0" fromto="0 0 -0.22 0 0 -0.07" size="0.06"/>

            <!-- joint4: a=0.0825, d=0, alpha=pi/2 -->
            <body name="link4" pos="0.0825 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895"
                        fullinertia="0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              <geom name="link4_c0" fromto="0 0 -0.06 0 0 0.06" size="0.06"/>

              <!-- joint5: a=-0.0825, d=0.384, alpha=-pi/2: pos = (-0.0825, 0.384, 0) -->
              <body name="link5" pos="-0.0825 0.384 0"
                    quat="0.7071067811865476 -0.7071067811865476 0 0">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946"
                          fullinertia="0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"/>
                <joint name="joint5" range="-2.8973 2.8973"/>
                <!-- Forearm near the elbow, and the thin bar that runs up to the wrist. -->
                <geom name="link5_c0" class="panda_hand_side" fromto="0 0 -0.31 0 0 -0.21"
                      size="0.06"/>
                <geom name="link5_c1" class="panda_hand_side" fromto="0 0.08 -0.2 0 0.08 -0.06"
                      size="0.025"/>

                <!-- joint6: a=0, d=0, alpha=pi/2 -->
                <body name="link6" quat="0.7071067811865476 0.7071067811865476 0 0">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555"
                            fullinertia="0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  <!-- Wrist housing around the joint6 axis. -->
                  <geom name="link6_c0" class="panda_hand_side" fromto="0 0 -0.07 0 0 0.01"
                        size="0.05"/>

                  <!-- joint7: a=0.088, d=0, alpha=pi/2 -->
                  <body name="link7" pos="0.088 0 0"
                        quat="0.7071067811865476 0.7071067811865476 0 0">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522"
                              fullinertia="0.012516 0.010027 0.004815
                                           -0.000428 -0.001196 -0.000741"/>
                    <joint name="joint7" range="-2.8973 2.8973"/>
                    <!-- Joint7 housing up to the flange plate. -->
                    <geom name="link7_c0" class="panda_hand_side" fromto="0 0 -0.06 0 0 0.065"
                          size="0.04"/>
                    <!-- flange: a=0, d=0.107, alpha=0, theta=0 -->
                    <site name="flange" pos="0 0 0.107" size="0.01" rgba="1 0 0 1"/>

                    <!-- Franka Hand on the flange, turned -pi/4 about z:
                         quat = (cos(pi/8), 0, 0, -sin(pi/8)). -->
                    <body name="hand" pos="0 0 0.107"
                          quat="0.9238795325112867 0 0 -0.3826834323650898">
                      <inertial pos="-0.01 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
                      <!-- Hand body: 0.204 m wide along y, 0.06 m deep, 0.06 m high. -->
                      <geom name="hand_c0" class="panda_hand_side"
                            fromto="0 -0.072 0.03 0 0.072 0.03" size="0.03"/>
                      <!-- Default end-effector frame: 0.1034 m beyond the flange, hand axes. -->
                      <site name="tcp" pos="0 0 0.1034" size="0.005" rgba="0 1 0 1"/>

                      <!-- Fingers: base 0.0584 m above the flange, opening q in [0, 0.04] m each.
                           At q = 0 both pads touch at y = 0; the pad surfaces sit at y = +-q.
                           Each finger is one capsule of radius 0.009 m reaching from 0.0574 to
                           0.1114 m above the flange (the tcp, 0.1034 m, lies between the pads,
                           near the finger tips). -->
                      <body name="left_finger" pos="0 0 0.0584" childclass="panda_finger">
                        <inertial pos="0 0.009 0.026" mass="0.015"
                                  diaginertia="2.375e-06 2.375e-06 7.5e-07"/>
                        <joint name="finger_joint1" axis="0 1 0"/>
                        <geom name="left_finger_c0" fromto="0 0.009 0.008 0 0.009 0.044"
                              size="0.009"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0584" childclass="panda_finger">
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
    </body>
  </worldbody>

  <actuator>
    <!-- Joint torque motors, ctrl in Nm. -->
    <motor name="actuator1" class="panda" joint="joint1" ctrlrange="-87 87" forcerange="-87 87"/>
    <motor name="actuator2" class="panda" joint="joint2" ctrlrange="-87 87" forcerange="-87 87"/>
    <motor name="actuator3" class="panda" joint="joint3" ctrlrange="-87 87" forcerange="-87 87"/>
    <motor name="actuator4" class="panda" joint="joint4" ctrlrange="-87 87" forcerange="-87 87"/>
    <motor name="actuator5" class="panda" joint="joint5" ctrlrange="-12 12" forcerange="-12 12"/>
    <motor name="actuator6" class="panda" joint="joint6" ctrlrange="-12 12" forcerange="-12 12"/>
    <motor name="actuator7" class="panda" joint="joint7" ctrlrange="-12 12" forcerange="-12 12"/>
    <!-- Finger position servos, ctrl = target opening in m (0 closed, 0.04 open). -->
    <position name="finger_actuator1" class="panda_finger" joint="finger_joint1"/>
    <position name="finger_actuator2" class="panda_finger" joint="finger_joint2"/>
  </actuator>
</mujoco>
