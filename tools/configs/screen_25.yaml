# Table I with the planner's candidates screened (tbe_sim experiment grasp --config
# tools/configs/screen_25.yaml): every candidate is predicted over 25 of the 100 particles, and
# the 4 with the best gain on those are predicted with the other 75 and ranked by their gains
# over the whole belief (docs/design.md, "Screening the candidates"). An approximation of the
# exact planner, off by default: on the in-episode corpus it picks the exact planner's candidate
# in about two plans of three.
screen_particles: 25
screen_keep: 4
