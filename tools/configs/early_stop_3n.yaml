# Table I with the robot's early stop at 3 N instead of 10 N during the localising motions
# (tbe_sim experiment grasp --config tools/configs/early_stop_3n.yaml): a push on a box ends once
# the estimated external force passes 3 N, a little above what sliding the 0.2 kg box takes
# (about 2 N), and the planner's and the filter's rollouts predict that stop. The grasp's motions
# keep 10 N (grasp_early_stop_force): its lift carries the box's weight. The paper stops "if the
# contact forces exceed a given threshold" without giving it; 10 N is this project's default
# (docs/design.md, "The early-stop force").
early_stop_force: 3
grasp_early_stop_force: 10
