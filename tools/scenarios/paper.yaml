# The paper's Table I protocol (Appendix E), as a scenario: a two-component Gaussian mixture
# prior with modes fixed in the workspace, sigma_pos 0.05 m, sigma_yaw 0.4 rad, equal weights,
# and the true box drawn from that same mixture (a calibrated prior). The modes sit 10 cm either
# side of the scene's nominal box (0.5, 0) along y, as the paper's Fig. 1 shows two clusters side
# by side on the table; docs/design.md ("Scenarios") gives the reasons. On the default scene this
# is tbe's default scenario, spelled out.
# tbe_sim experiment grasp --config tools/scenarios/paper.yaml
scenario:
  name: paper
  modes:
    - {centre: [0.5, -0.1, 0.0], weight: 0.5}   # m, m, rad
    - {centre: [0.5, 0.1, 0.0], weight: 0.5}
  sigma_pos: 0.05
  sigma_yaw: 0.4
  truth: mixture
  max_iterations: 15
  grasp_threshold: 0.75
