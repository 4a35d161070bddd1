# Table I with the planner's candidates screened on held pairs (tbe_sim experiment grasp
# --config tools/configs/screen_hold.yaml): every candidate is predicted over every particle with
# each touched pair's physics held 4 ms after its first touch, and the 4 with the best gain on
# that are predicted exactly and ranked by their exact gains (docs/design.md, "Screening the
# candidates"). An approximation of the exact planner, off by default.
screen_hold: 0.004
screen_keep: 4
