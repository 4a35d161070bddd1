# The paper's particle filter as written, beside tbe's default filter (docs/design.md,
# "Conventions this implementation fixes"): Eq. 21 scored per reading, resampling only below the
# weight floor, contact-aware candidates scored on the last measurement, no Metropolis-Hastings
# moves, no penalty on a particle the robot would have stopped on, and the paper's contact rates.
# Combine it with a scenario by copying its keys into that file.
reading_grouping: each       # every reading is one factor of Eq. 21
contact_replace_share: 0     # no resampling forced by a contact ...
weight_floor_factor: 0.001   # ... only when a weight falls below the floor (kPaperWeightFloorFactor, as Table II)
contact_resampling_trigger: last  # contact-aware when the last measurement is a contact ("the last observation")
score_sequence: false        # contact-aware candidates scored on the last measurement only
move_steps: 0                # no Metropolis-Hastings moves after resampling
early_stop_likelihood: 1     # the paper's filter does not penalise a prediction the early stop contradicts
alpha_tp: 0.5                # the paper's contact rates (tbe's defaults are the simulated sensor's)
alpha_fp: 0.1
