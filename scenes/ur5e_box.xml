<!--
  The UR5e-class arm of scenes/ur5e.xml (included whole) on the table of scenes/panda_box.xml,
  with the same box on a free joint 0.5 m in front of it. Written the ordinary way: MuJoCo's
  default collision="all" with the contype / conaffinity bits of ur5e.xml (the robot touches the
  table and the box, never itself), no contact pair list, MuJoCo's contact defaults otherwise.
  MuJoCo 2.2.2 MJCF; units m, kg, s, rad; the world frame is the robot base frame and the table
  top is the plane z = 0.

  KEYFRAME `home`: UR's usual upright pose with the tool pointing down,
  q = (0, -pi/2, pi/2, -pi/2, -pi/2, 0): tcp at about (0.49, 0.13, 0.38), fingers open (0.04 m
  each, servo targets 0.04), arm torques 0, the box resting at its default pose.
  qpos layout (nq = 15): joint1..joint6 (6), finger_joint1, finger_joint2 (2), box_joint (7).
-->
<mujoco model="ur5e_box">
  <include file="ur5e.xml"/>

  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81" cone="elliptic"
          impratio="10"/>

  <worldbody>
    <light name="top" pos="0.3 0 2.5" dir="0 0 -1" directional="true"/>
    <geom name="table" type="plane" pos="0.35 0 0" size="0.6 0.6 0.05" contype="1"
          conaffinity="1" friction="1 0.005 0.0001" rgba="0.6 0.45 0.3 1"/>
    <!-- Box: 0.10 x 0.05 x 0.06 m, 0.2 kg, as in panda_box.xml. -->
    <body name="box" pos="0.5 0 0.03">
      <freejoint name="box_joint"/>
      <geom name="box_geom" type="box" size="0.05 0.025 0.03" mass="0.2" contype="1"
            conaffinity="1" friction="1 0.005 0.0001" rgba="0.2 0.5 0.9 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="home"
         qpos="0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966 -1.5707963267948966 0
               0.04 0.04  0.5 0 0.029892 1 0 0 0"
         ctrl="0 0 0 0 0 0  0.04 0.04"/>
  </keyframe>
</mujoco>
