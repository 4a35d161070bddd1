# The paper's scenario with a tight budget: at most 8 localising motions before the grasp.
# tbe_sim experiment grasp --config tools/scenarios/tight_budget.yaml
scenario:
  name: tight_budget
  modes:
    - {centre: [0.5, -0.1, 0.0], weight: 0.5}
    - {centre: [0.5, 0.1, 0.0], weight: 0.5}
  sigma_pos: 0.05
  sigma_yaw: 0.4
  truth: mixture
  max_iterations: 8
  grasp_threshold: 0.75
