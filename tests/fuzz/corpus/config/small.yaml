particles: 40
weight_term: history
prior_offset: [0.01, 0.2]
contact_noise: [0.01, 0.01, 0.1]
