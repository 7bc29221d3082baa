# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: a 5 ms first-order lag between the FMU's force command and the force on the plant
# (realism.actuator_time_constant = 0.005 s). Why: an electric actuator's current loop and drive are not
# instantaneous; 5 ms is half a sample period T = 10 ms.
extends: ../paper_controlled_multibody.yaml
description: "Robustness: 5 ms first-order actuator lag"
realism:
  actuator_time_constant: 0.005
outputs:
  animation: false
