# Robustness set (one case of ../../sweeps/robustness.yaml): the measurement-noise case (measurement_noise.yaml, the
# main job with the controller's inputs noisy at data-sheet levels, the same seed) with one sample (10 ms) of
# measurement delay as well (delay_1_step.yaml's): the two together, as a real sensor chain has them. Reported, not
# pass/fail.
extends: measurement_noise.yaml
description: "Robustness (reported): measurement noise (data-sheet levels, seed 20251) plus one sample of measurement delay"
realism:
  measurement_delay_steps: 1
