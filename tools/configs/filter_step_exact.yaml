# Table I with the filter's lazy rollouts started step-exactly, as the planner's are (tbe_sim
# experiment grasp --config tools/configs/filter_step_exact.yaml): a particle's full physics starts
# at the first physics step at which the executed arm-only motion comes within 1 mm of its resting
# box, instead of at its touch window's first reading (docs/design.md, "Lazy rollouts"). The same
# model, fewer steps; it changes the episodes' predictions, so it is off by default.
filter_touch_step_margin: 0.001
