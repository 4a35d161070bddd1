<!--
  The default world of tbe: the Franka Panda (scenes/panda.xml, included whole) standing on a table,
  and a box on a free joint in front of it. MuJoCo 2.2.2 MJCF; units m, kg, s, rad.

  FRAMES: the world frame is the robot base frame. link0 sits at the world origin and the table
  top is the plane z = 0 (the robot is bolted onto the table top, as in a usual tabletop set-up),
  so heights above the table are world z coordinates.

  TABLE: static plane geom `table`, the plane z = 0 (drawn as 1.2 m in x, from -0.25 to 0.95, by
  1.2 m in y, from -0.6 to 0.6). A plane rather than a thin box: MuJoCo rejects a geom wholly
  above a plane with one dot product, while a 1.2 m box passes the bounding-sphere test of every
  link and costs a box-capsule test each, a third of a physics step in free motion. The table is
  therefore unbounded; every box pose used here lies well inside the drawn area. link0 is welded
  to the world, so MuJoCo never tests it against the table (same weld body); links 1-7 stay above
  it in every pose used here.

  BOX: body `box` with free joint `box_joint` and one box geom `box_geom`, full size
  0.10 m (x, length) by 0.05 m (y, width) by 0.06 m (z, height): half sizes 0.05 0.025 0.03.
  Mass 0.2 kg (uniform, inertia from the geom). Sliding friction 1.0 (MuJoCo takes the larger
  friction of the two geoms in contact, so box-finger and box-table contacts both use 1.0).
  Default pose: centre at (0.5, 0, 0.03), yaw 0, i.e. resting on the table 0.5 m in front of the
  robot, its 5 cm width along the world y axis. In the home pose the hand's finger axis (hand y)
  is parallel to world y, so a top-down grasp closes the fingers across the 5 cm width
  (opening range of the hand: 0 to 0.08 m).

  OPTIONS: timestep 0.001 s (1 kHz, the Panda's control rate), Euler integrator (semi-implicit
  Euler; joint damping is integrated implicitly; MuJoCo 2.2 has Euler, RK4 and implicit, no
  implicitfast). Gravity 9.81 m/s^2 along -z. Contacts: elliptic friction cones with
  impratio 10 (frictional constraints 10 times stiffer than normal ones): with MuJoCo's default
  pyramidal cone a box held in the hand creeps out of the soft finger contacts at about 9 mm/s,
  with these settings at about 0.2 mm/s (see the grasp notes in panda.xml). Otherwise MuJoCo's
  contact defaults (condim 3, solref 0.02 1, solimp 0.9 0.95 0.001): the resting box sinks
  0.108 mm into the table, so the keyframe puts its centre at z = 0.029892.

  CONTACT PAIRS: collision="predefined" with every pair listed in <contact> below: the table
  with each robot geom but link0's (welded to the world) and with the box, and the box with each
  robot geom, with the parameters MuJoCo would mix from the two geoms (the finger pairs' solref
  0.015 is the mean of the fingers' 0.01 and the others' 0.02). These are exactly the pairs
  MuJoCo's broadphase would hand on, so the contacts and every step are bit-identical to the
  default collision="all"; only the broadphase (an eigen-decomposition and two sorts every step,
  the larger part of collision detection here) is skipped. A geom added to this scene needs its pairs here too
  (tests/engine/mujoco/test_scenes.cpp checks the list against the broadphase's rule).

  SIZES: at most 50 contacts and 200 scalar constraints (MuJoCo's defaults are 100 and 500). A
  rollout's mjData is cleared at its start, and mj_resetData clears the njmax x njmax efc_AR block
  with it: 2 MB (36 us, three physics steps) at the defaults, 0.3 MB (7 us) here. The most seen in
  6,000 naive planning rollouts is 6 contacts and 20 rows (box on the table, hand on the box);
  a fuller buffer raises MuJoCo's contact_full / constraint_full warning, which marks a rollout
  invalid.

  KEYFRAME `home`: the Panda's usual ready pose q = (0, -0.785, 0, -2.356, 0, 1.571, 0.785),
  fingers open (0.04 m each, servo targets 0.04), arm torques 0, box resting at its default pose
  (settled into the table contact).
  qpos layout (nq = 16): joint1..joint7 (7), finger_joint1, finger_joint2 (2),
  box_joint (x y z qw qx qy qz) (7). ctrl layout (nu = 9): actuator1..7 (Nm), finger_actuator1,
  finger_actuator2 (m).
-->
<mujoco model="panda_box">
  <include file="panda.xml"/>

  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81" cone="elliptic"
          impratio="10" collision="predefined"/>
  <size nconmax="50" njmax="200"/>

  <worldbody>
    <light name="top" pos="0.3 0 2.5" dir="0 0 -1" directional="true"/>
    <!-- Table: top surface at z = 0. -->
    <geom name="table" type="plane" pos="0.35 0 0" size="0.6 0.6 0.05" contype="1"
          conaffinity="1" friction="1 0.005 0.0001" rgba="0.6 0.45 0.3 1"/>
    <!-- Box: 0.10 x 0.05 x 0.06 m, 0.2 kg, resting on the table 0.5 m in front of the robot. -->
    <body name="box" pos="0.5 0 0.03">
      <freejoint name="box_joint"/>
      <geom name="box_geom" type="box" size="0.05 0.025 0.03" mass="0.2" contype="1"
            conaffinity="1" friction="1 0.005 0.0001" rgba="0.2 0.5 0.9 1"/>
    </body>
  </worldbody>

  <!-- The broadphase's pairs, listed (CONTACT PAIRS above); MuJoCo orders them by body pair. -->
  <contact>
    <pair geom1="table" geom2="link1_c0"/>
    <pair geom1="table" geom2="link2_c0"/>
    <pair geom1="table" geom2="link3_c0"/>
    <pair geom1="table" geom2="link4_c0"/>
    <pair geom1="table" geom2="link5_c0"/>
    <pair geom1="table" geom2="link5_c1"/>
    <pair geom1="table" geom2="link6_c0"/>
    <pair geom1="table" geom2="link7_c0"/>
    <pair geom1="table" geom2="hand_c0"/>
    <pair geom1="table" geom2="left_finger_c0" solref="0.015 1"/>
    <pair geom1="table" geom2="right_finger_c0" solref="0.015 1"/>
    <pair geom1="table" geom2="box_geom"/>
    <pair geom1="link0_c0" geom2="box_geom"/>
    <pair geom1="link1_c0" geom2="box_geom"/>
    <pair geom1="link2_c0" geom2="box_geom"/>
    <pair geom1="link3_c0" geom2="box_geom"/>
    <pair geom1="link4_c0" geom2="box_geom"/>
    <pair geom1="link5_c0" geom2="box_geom"/>
    <pair geom1="link5_c1" geom2="box_geom"/>
    <pair geom1="link6_c0" geom2="box_geom"/>
    <pair geom1="link7_c0" geom2="box_geom"/>
    <pair geom1="hand_c0" geom2="box_geom"/>
    <pair geom1="left_finger_c0" geom2="box_geom" solref="0.015 1"/>
    <pair geom1="right_finger_c0" geom2="box_geom" solref="0.015 1"/>
  </contact>

  <keyframe>
    <key name="home"
         qpos="0 -0.785 0 -2.356 0 1.571 0.785  0.04 0.04  0.5 0 0.029892 1 0 0 0"
         ctrl="0 0 0 0 0 0 0  0.04 0.04"/>
  </keyframe>
</mujoco>
