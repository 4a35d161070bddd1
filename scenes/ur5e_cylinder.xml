<!--
  The UR5e-class arm of scenes/ur5e.xml (included whole) and the standing cylinder of
  scenes/panda_cylinder.xml on its table: the second arm with one of the object issue's objects.
  Run it with the arm's robot section: tbe_sim --scene scenes/ur5e_cylinder.xml
  --config tools/configs/ur5e.yaml.

  TABLE: plane geom `tabletop`, z = 0 (drawn 1.2 m by 1.2 m about (0.35, 0)).
  OBJECT: body `can` on a free joint, one cylinder geom `can_shell`: radius 0.025 m, height
  0.10 m (half-length 0.05), 0.2 kg, as in panda_cylinder.xml. Nominal pose: standing upright
  0.5 m in front of the robot at panda_cylinder.xml's settled height (the same can, table and
  contact options).
  OPTIONS: ur5e.xml's (1 kHz, Euler) with elliptic friction cones (impratio 10), as
  ur5e_box.xml.
  KEYFRAME `home`: ur5e_box.xml's upright pose with the tool pointing down, fingers open, the
  can at its nominal pose.
  qpos layout (nq = 15): joint1..joint6, finger_joint1, finger_joint2, the can's free joint
  (x y z qw qx qy qz).
-->
<mujoco model="ur5e_cylinder">
  <include file="ur5e.xml"/>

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
         qpos="0 -1.5707963267948966 1.5707963267948966 -1.5707963267948966 -1.5707963267948966 0
               0.04 0.04  0.5 0 0.049858 1 0 0 0"
         ctrl="0 0 0 0 0 0  0.04 0.04"/>
  </keyframe>
</mujoco>
