# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: actuator damping plant.parameters.legs.damping = 8 N s/m (the main job: 2 N s/m, the default of
# model/parameters.py LegParameters.damping). Why: four times the nominal damping (a high-friction actuator or
# gearbox). The rotation design counts the actuators' damping in its plant model (model/parameters.py
# RotationDesign), so this is that model's error.
extends: ../paper_controlled_multibody.yaml
description: "Robustness: actuator damping 8 N s/m (main job 2 N s/m)"
plant:
  parameters:
    legs: {damping: 8}
outputs:
  animation: false
