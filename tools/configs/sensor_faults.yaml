# Table I with sensor faults (tbe_sim experiment grasp --config tools/configs/sensor_faults.yaml).
sensor_dropout_rate: 0.01                            # 1 % of the cycles report a stale state
torque_bias_drift: [0.01, 0.01, 0.01, 0.01, 0.01, 0, 0]  # Nm/s on joints 1-5, from each reset
