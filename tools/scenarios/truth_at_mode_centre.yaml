# The easy scenario (tbe's default before the paper's protocol): the true box uniform within
# +-3 cm and +-0.3 rad of the scene's nominal pose, the prior's first mode on it and the second
# 2 x prior_offset away on a random side, so any contact tells the modes apart.
# tbe_sim experiment grasp --config tools/scenarios/truth_at_mode_centre.yaml
scenario:
  name: truth_at_mode_centre
  truth: nominal_uniform
  prior: around_truth
prior_offset: [0.0, 0.1]
