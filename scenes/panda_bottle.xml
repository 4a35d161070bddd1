<!--
  The Panda (scenes/panda.xml, included whole) and an object of two geoms, a bottle, on a table,
  written the ordinary way (issue 34): MuJoCo's default collision="all", names of its own.

  TABLE: plane geom `counter`, z = 0 (drawn 1.2 m by 1.2 m about (0.35, 0)).
  OBJECT: body `bottle` on a free joint with two cylinder geoms: `bottle_belly`, radius 0.03 m,
  height 0.10 m, centred on the body origin, and `bottle_neck`, radius 0.012 m, height 0.06 m,
  standing on it (centre 0.08 m above the origin); 0.25 kg and 0.03 kg. Nominal pose: standing
  0.5 m in front of the robot, the body at (0.5, 0, 0.05) less its settling into the table
  contact.
  OPTIONS and KEYFRAME `home` as in panda_cylinder.xml; qpos layout (nq = 16): joint1..joint7,
  finger_joint1, finger_joint2, the bottle's free joint (x y z qw qx qy qz).
-->
<mujoco model="panda_bottle">
  <include file="panda.xml"/>

  <option cone="elliptic" impratio="10"/>

  <worldbody>
    <light name="top" pos="0.3 0 2.5" dir="0 0 -1" directional="true"/>
    <geom name="counter" type="plane" pos="0.35 0 0" size="0.6 0.6 0.05"
          rgba="0.6 0.45 0.3 1"/>
    <body name="bottle" pos="0.5 0 0.05">
      <freejoint/>
      <geom name="bottle_belly" type="cylinder" size="0.03 0.05" mass="0.25"
            rgba="0.2 0.45 0.8 1"/>
      <geom name="bottle_neck" type="cylinder" size="0.012 0.03" pos="0 0 0.08" mass="0.03"
            rgba="0.2 0.45 0.8 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="home"
         qpos="0 -0.785 0 -2.356 0 1.571 0.785  0.04 0.04  0.5 0 0.049858 1 0 0 0"
         ctrl="0 0 0 0 0 0 0  0.04 0.04"/>
  </keyframe>
</mujoco>
