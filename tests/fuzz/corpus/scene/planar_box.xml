<!--
  Planar world for the filter ablation (tbe): a point-like probe pushes a box on a plane.
  MuJoCo 2.2.2 MJCF; units m, kg, s, rad. Everything moves in the horizontal plane z = 0.03.

  PROBE: body `probe`, a sphere of radius 0.01 m (geom `probe_geom`, 0.1 kg), moved in x and y by
  slide joints `probe_x`, `probe_y` (range +-0.5 m) and driven by two position servos
  `probe_x_servo`, `probe_y_servo`: ctrl is the target coordinate in m, stiffness kp = 500 N/m,
  force clamped to +-10 N, joint damping 15 N s/m (close to critical:
  15 / (2 sqrt(500 * 0.1)) = 1.06). qpos of probe_x, probe_y is the probe centre's world x, y
  (probe_x has ref = -0.15), and qpos0 puts the probe at (-0.15, 0), 0.09 m clear of the box.
  Note that ctrl = 0 (MuJoCo's reset value) drives the probe into the box: set the servo
  targets, e.g. from keyframe `start`, before stepping.

  BOX: body `box`, one box geom `box_geom` with full size 0.10 m (x) by 0.05 m (y) by 0.06 m (z),
  half sizes 0.05 0.025 0.03 (the same box as scenes/panda_box.xml), mass 0.2 kg, centred at the
  origin. Planar degrees of freedom: slide `box_x` (world x), slide `box_y` (world y), hinge
  `box_yaw` (about world z, through the box centre), all unlimited; qpos = (x, y, yaw) relative to
  the default pose. There is no free joint here, unlike panda_box.xml.

  QUASI-STATIC PUSHING: gravity is off (no degree of freedom moves along z, so gravity would do
  nothing but fill qfrc_bias with zeros) and the box does not touch the floor (the floor is
  visual only: contype = conaffinity = 0). The table's support friction is instead modelled as
  Coulomb friction on the box joints (frictionloss, a MuJoCo friction constraint): 1.0 N on
  box_x and box_y (mu m g with mu = 0.5, m = 0.2 kg, g = 9.81 m/s^2, rounded) and 0.02 Nm on
  box_yaw (about mu m g times the mean distance of the support area from its centre). A box that
  is not pushed stops at once and stays, so its motion follows the probe quasi-statically.
  Small viscous damping (0.5 N s/m, 0.005 Nm s/rad) takes out what is left of any velocity.
  Probe-box contact: condim 3, friction 0.5.

  OPTIONS: timestep 0.001 s, Euler integrator (joint damping implicit), gravity 0.

  KEYFRAME `start`: probe at (-0.15, 0) with servo targets there, box at its default pose.
  qpos layout (nq = 5): probe_x, probe_y, box_x, box_y, box_yaw. ctrl (nu = 2): probe_x_servo,
  probe_y_servo.
-->
<mujoco model="planar_box">
  <compiler angle="radian"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 0"/>

  <worldbody>
    <light name="top" pos="0 0 2" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="1 1 0.01" contype="0" conaffinity="0"
          rgba="0.8 0.8 0.8 1"/>

    <!-- ref = -0.15 makes qpos of probe_x the world x of the probe centre. -->
    <body name="probe" pos="-0.15 0 0.03">
      <joint name="probe_x" type="slide" axis="1 0 0" ref="-0.15" limited="true" range="-0.5 0.5"
             damping="15"/>
      <joint name="probe_y" type="slide" axis="0 1 0" limited="true" range="-0.5 0.5"
             damping="15"/>
      <geom name="probe_geom" type="sphere" size="0.01" mass="0.1" contype="1" conaffinity="1"
            condim="3" friction="0.5 0.005 0.0001" rgba="0.9 0.2 0.2 1"/>
    </body>

    <body name="box" pos="0 0 0.03">
      <joint name="box_x" type="slide" axis="1 0 0" frictionloss="1.0" damping="0.5"/>
      <joint name="box_y" type="slide" axis="0 1 0" frictionloss="1.0" damping="0.5"/>
      <joint name="box_yaw" type="hinge" axis="0 0 1" frictionloss="0.02" damping="0.005"/>
      <geom name="box_geom" type="box" size="0.05 0.025 0.03" mass="0.2" contype="1"
            conaffinity="1" condim="3" friction="0.5 0.005 0.0001" rgba="0.2 0.5 0.9 1"/>
    </body>
  </worldbody>

  <actuator>
    <position name="probe_x_servo" joint="probe_x" kp="500" ctrllimited="true"
              ctrlrange="-0.5 0.5" forcelimited="true" forcerange="-10 10"/>
    <position name="probe_y_servo" joint="probe_y" kp="500" ctrllimited="true"
              ctrlrange="-0.5 0.5" forcelimited="true" forcerange="-10 10"/>
  </actuator>

  <keyframe>
    <key name="start" qpos="-0.15 0  0 0 0" ctrl="-0.15 0"/>
  </keyframe>
</mujoco>
