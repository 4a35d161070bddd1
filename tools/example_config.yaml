# Every key tbe_sim --config accepts, at its default (docs/design.md's defaults and the engine's).
particles: 100            # N_p
candidates: 20            # N_cand
rho: 6                    # nearest neighbours of the kernel Omega
alpha_tp: 0.5             # smooth measurement model (Eq. 21)
alpha_fp: 0.1
gamma: 1000               # 1/m
grasp_threshold: 0.75     # P(grasp success) that ends localisation
max_iterations: 15
sigma_pos: 0.05           # m, prior
sigma_yaw: 0.4            # rad, prior
prior_offset: [0.0, 0.1]  # m; without scenario modes the two prior modes are 2 x offset apart
scenario:                 # where the prior's modes are and how the true box is drawn
  name: paper             # recorded in a sweep's provenance
  truth: mixture          # nominal_uniform | mixture | mode_centre
  prior: fixed            # fixed | around_truth (one mode on the true box; truth nominal_uniform)
  # modes: [{centre: [x, y, yaw], weight: w}, ...] (m, m, rad): fixed in the world; without
  # them the nominal box -+ prior_offset, equal weights (tools/scenarios/ holds others)
lambda_w: 1.0             # weight of the weight-entropy term of the gain
lambda_omega: 1.0         # weight of the density term
yaw_scale: 0.05           # m per rad in the entropy coordinates
weight_term: grouped      # grouped | pairwise | history
measurement_model: smooth # smooth | binary
reading_grouping: runs    # runs | each: how a motion's readings combine in the filter
method: proposed          # proposed | uninformed
rollout: lazy             # lazy | naive
resample: true
eval_period: 0.04         # s between evaluation steps of Alg. 1
near_contact_margin: 0.003  # m, lazy rollouts: clearance on top of the hand's sweep
touch_step_margin: 0.001  # m, lazy planning: full physics from the first step this near
filter_touch_step_margin: 0  # m, filter: full physics from the first step this near (0: from the window's first reading)
screen_particles: 0       # planning approximation: screen candidates on this many particles (0 off)
screen_keep: 4            # candidates a screen passes on to be predicted exactly
planning_dt: 0.004        # s, the planner's and filter's physics step
measurement_period: 0.02  # s
contact_threshold: 2.0    # Nm on the norm of tau_ext over joints 1-5
approach_height: 0.12     # m, candidate approach via-point above the target
velocity_scale: 0.5       # share of the Panda's velocity limits candidates use
acceleration_scale: 0.5
settle_time: 0.3          # s held after each motion; the filter lets pushed boxes settle as long
early_stop_force: 10      # N: the robot ends a motion above this ||F_ext||; planner and filter model it
grasp_early_stop_force: 10  # N: the same during the grasp's motions (the lift carries the box)
retreat_height: 0.08      # m the hand is lifted after a motion that measured a contact (0: off)
weight_floor_factor: 0.1  # resample when any weight < factor / N
contact_samples: 2000     # M, candidates of the contact-aware resampling
contact_noise: [0.03, 0.03, 0.3]        # m, m, rad: their noise
contact_replace_share: 0.5              # share of particles a contact replaces at least
score_sequence: true      # score them against the whole motion's measurements
move_steps: 2             # Metropolis-Hastings moves after resampling (0: off)
move_scale: 0.5           # their step: this share of the belief's spread per coordinate
move_history: 32          # earlier motions their target's likelihood covers
systematic_jitter: [0.002, 0.002, 0.02] # m, m, rad: jitter of duplicates after systematic resampling
# The simulated robot (tbe_sim; tbe::load_simulated_config). How the truth world differs from
# the planner's model, its sensors and injected faults:
truth_box_mass_scale: 1.0               # multiplies the true box's mass and inertia
truth_friction_scale: 1.0               # multiplies every geom's sliding friction
truth_box_size_error: [0.0, 0.0, 0.0]   # m, added to the true box's half sizes
torque_noise_std: 0.05                  # Nm per joint and cycle
torque_bias_max: 0.1                    # Nm, per-joint bias drawn from U(-max, max)
observer_gain: 100.0                    # 1/s, the external-torque observer's K_O
sensor_dropout_rate: 0.0                # stale states per cycle, [0, 1]
torque_bias_drift: [0, 0, 0, 0, 0, 0, 0]  # Nm/s per joint
