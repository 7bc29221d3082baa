# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: payload 0 kg (plant.parameters.payload.mass; the main job: 6.5 kg). The ramp time stays 30 s so that the
# metric windows stay 70-170 s. Why: the translation gain is robust over 1.36-10.1 kg by design (fmu/DESIGN_NOTES.md);
# the bare top is the other end of the range the rotation loop must hold.
extends: ../paper_controlled_multibody.yaml
description: "Robustness: payload 0 kg (main job 6.5 kg)"
plant:
  parameters:
    payload: {mass: 0.0}
outputs:
  animation: false
