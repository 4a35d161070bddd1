<!--
  The Panda (scenes/panda.xml, included whole) and a convex mesh object, a wedge, on a table,
  written the ordinary way (issue 34): MuJoCo's default collision="all", names of its own.

  TABLE: plane geom `worktop`, z = 0 (drawn 1.2 m by 1.2 m about (0.35, 0)).
  OBJECT: body `wedge` on a free joint, one mesh geom `wedge_hull` of scenes/wedge.obj (written by
  tools/make_wedge_mesh.py): a triangular prism, its ridge 0.05 m long along the body's y axis
  over an isosceles triangle of base 0.10 m (x) and height 0.06 m (z), the default box's size;
  0.2 kg. MuJoCo and tbe collide a mesh through its convex hull (here the mesh itself). The mesh's
  bounding box is centred on the body origin. Nominal pose: resting on its base 0.5 m in front of
  the robot, the body at (0.5, 0, 0.03) less its settling into the table contact.
  OPTIONS and KEYFRAME `home` as in panda_cylinder.xml; qpos layout (nq = 16): joint1..joint7,
  finger_joint1, finger_joint2, the wedge's free joint (x y z qw qx qy qz).
-->
<mujoco model="panda_wedge">
  <include file="panda.xml"/>

  <option cone="elliptic" impratio="10"/>

  <asset>
    <mesh name="wedge_mesh" file="wedge.obj"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.3 0 2.5" dir="0 0 -1" directional="true"/>
    <geom name="worktop" type="plane" pos="0.35 0 0" size="0.6 0.6 0.05"
          rgba="0.6 0.45 0.3 1"/>
    <body name="wedge" pos="0.5 0 0.03">
      <freejoint/>
      <geom name="wedge_hull" type="mesh" mesh="wedge_mesh" mass="0.2" rgba="0.3 0.7 0.35 1"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="home"
         qpos="0 -0.785 0 -2.356 0 1.571 0.785  0.04 0.04  0.5 0 0.029797 1 0 0 0"
         ctrl="0 0 0 0 0 0 0  0.04 0.04"/>
  </keyframe>
</mujoco>
