# The paper's contact-model rates instead of tbe's defaults (tbe_sim experiment grasp --config
# tools/configs/paper_contact.yaml): alpha_tp 0.5 and alpha_fp 0.1 (its hyperparameters). tbe's
# defaults are the rates of the simulated sensor, which reads a contact when ||tau_ext[1..5]||
# passes 2 Nm under 0.05 Nm of torque noise (docs/results.md, "Choosing the defaults by data").
alpha_tp: 0.5
alpha_fp: 0.1
