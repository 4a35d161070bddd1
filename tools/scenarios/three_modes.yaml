# A harder scenario than the paper's: three equally likely modes (the paper's two and a third
# 12 cm further out in x), the truth drawn from the mixture.
# tbe_sim experiment grasp --config tools/scenarios/three_modes.yaml
scenario:
  name: three_modes
  modes:
    - {centre: [0.5, -0.1, 0.0], weight: 1}
    - {centre: [0.5, 0.1, 0.0], weight: 1}
    - {centre: [0.62, 0.0, 0.0], weight: 1}
  sigma_pos: 0.05
  sigma_yaw: 0.4
  truth: mixture
  max_iterations: 15
  grasp_threshold: 0.75
