# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: one communication step (H = 10 ms) of measurement delay on every controller input
# (realism.measurement_delay_steps = 1). Why: sensor pipelines and fieldbuses deliver a sample late; the rotation
# design claims to hold one sample of delay (model/parameters.py RotationDesign).
extends: ../paper_controlled_multibody.yaml
description: "Robustness: one communication step of measurement delay"
realism:
  measurement_delay_steps: 1
outputs:
  animation: false
