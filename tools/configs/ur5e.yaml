# The UR5e-class arm of scenes/ur5e.xml (6 joints), for its scenes scenes/ur5e_box.xml and
# scenes/ur5e_cylinder.xml: tbe_sim --scene scenes/ur5e_box.xml --config tools/configs/ur5e.yaml.
# The names are the scene's; the limits are the arm's datasheet values (scenes/ur5e.xml, LIMITS);
# the gains are the Panda's per joint kind (the base, shoulder and elbow the Panda's first four,
# the three wrist joints its last three), the grasp gains half of them as the Panda's.
robot:
  arm_joints: [joint1, joint2, joint3, joint4, joint5, joint6]
  arm_actuators: [actuator1, actuator2, actuator3, actuator4, actuator5, actuator6]
  finger_joints: [finger_joint1, finger_joint2]
  finger_actuators: [finger_actuator1, finger_actuator2]
  tcp_site: tcp
  contact_bodies: [wrist2_link, wrist3_link, hand, left_finger, right_finger]
  sensing_joints: 4
  home_keyframe: home
  velocity_limits: [3.1416, 3.1416, 3.1416, 3.1416, 3.1416, 3.1416]
  acceleration_limits: [8, 8, 8, 15, 15, 15]
  stiffness: [600, 600, 600, 250, 150, 50]
  damping: [50, 50, 50, 30, 25, 15]
  grasp_stiffness: [300, 300, 300, 125, 75, 25]
  grasp_damping: [35, 35, 35, 21, 18, 11]
