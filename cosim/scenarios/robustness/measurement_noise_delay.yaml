# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml) with the measurement-noise case's
# noise (measurement_noise.yaml: the same channels, data-sheet levels and seed; its header says where each level comes
# from) and delay_1_step.yaml's one sample (10 ms) of measurement delay together, as a real sensor chain has both.
#
# Varies: Gaussian measurement noise on the controller's inputs plus one step of measurement delay. Reported, not
# pass/fail.
extends: ../paper_controlled_multibody.yaml
description: "Robustness (reported): measurement noise (data-sheet levels, seed 20251) plus one step of measurement delay"
realism:
  measurement_delay_steps: 1
  noise:
    seed: 20251
    top_position_m: 6.0e-06
    top_rotation_rad: 3.0e-05
    top_velocity_m_s: 0.00085
    top_angular_velocity_rad_s: 0.0017
    base_position_m: 0.0001
    base_rotation_rad: 0.00035
    base_velocity_m_s: 0.01
    base_angular_velocity_rad_s: 0.00086
    base_acceleration_m_s2: 0.01
    base_angular_acceleration_rad_s2: 0.12
outputs:
  animation: false
