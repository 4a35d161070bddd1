<!--
  The Panda (scenes/panda.xml, included whole) and a standing cylinder on a table, written the
  ordinary way (issue 34): MuJoCo's default collision="all" (no contact pair list), names of its
  own. tbe finds the object as the scene's one body on a free joint and its support as the plane
  it rests on (docs/design.md, "The object").

  TABLE: plane geom `tabletop`, z = 0 (drawn 1.2 m by 1.2 m about (0.35, 0)).
  OBJECT: body `can` on a free joint, one cylinder geom `can_shell`: radius 0.025 m (5 cm across,
  like the default box's width), height 0.10 m (half-length 0.05), 0.2 kg. Nominal pose: standing
  upright 0.5 m in front of the robot, its centre at (0.5, 0, 0.05) less its settling into the
  table contact (the keyframe's z, from a 2 s settle under gravity).
  OPTIONS: the Panda's (1 kHz, Euler) with panda_box.xml's elliptic friction cones (impratio 10)
  so that a grasped object does not creep out of the fingers.
  KEYFRAME `home`: the Panda's ready pose, fingers open, the can at its nominal pose.
  qpos layout (nq = 16): joint1..joint7, finger_joint1, finger_joint2, the can's free joint
  (x y z qw qx qy qz).
-->
<mujoco model="panda_cylinder">
  <include file="panda.xml"/>

  <option cone="elliptic" impratio="10"/>

  <worldbody>
    <light name="top" pos="0.3 0 2.5" dir="0 0 -1" directional="true"/>
    <geom name="tabletop" type="plane" pos="0.35 0 0" size="0.6 0.6 0.05"
          rgba="0.6 0.45 0.3 1"/>
    <body name="can" pos="0.5 0 0.05">
      <freejoint/>
      <geom name="can_shell" type="cylinder" size="0.025 0.05" mass="0.2"
            rgba="0.85 0.3 0.2 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="home"
         qpos="0 -0.785 0 -2.356 0 1.571 0.785  0.04 0.04  0.5 0 0.049858 1 0 0 0"
         ctrl="0 0 0 0 0 0 0  0.04 0.04"/>
  </keyframe>
</mujoco>
