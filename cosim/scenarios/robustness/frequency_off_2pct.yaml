# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: the deck's frequency 2 % off the internal model's: base_motion.sigma_p = 1.02 x 0.4 pi = 1.2817698026646356
# rad/s, all of eq. (25)'s components move with it, while the controller keeps sigma_r = 0.4 pi (the parameters'
# sigma_p is untouched; the FMU's resonators sit at 0.2, 0.5, 1 and 2 sigma_r). Why: a real sea's frequency is
# never exactly the one tuned into an internal model. Reported, not pass/fail. The motion repeats every
# 50 / 1.02 = 49.02 s: the metrics take the last two such periods (71.96-170 s); 98.04 s is not a whole number of
# communication steps, so summary.json marks the window incomplete and has no spectral split of the translation error.
extends: ../paper_controlled_multibody.yaml
description: "Robustness (reported): deck frequency 2 % above the internal model's"
base_motion:
  sigma_p: 1.2817698026646356
outputs:
  animation: false
