# Table I under model mismatch: the truth world's box is heavier, slipperier and larger than the
# planner's model (tbe_sim experiment grasp --config tools/configs/model_mismatch.yaml).
truth_box_mass_scale: 1.5               # 0.3 kg against the model's 0.2 kg
truth_friction_scale: 0.8               # every geom's sliding friction, 0.8 against 1.0
truth_box_size_error: [0.002, 0.001, 0.0]  # m on the half sizes: 104 x 52 mm against 100 x 50
