# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: leg masses x1.5: plant.parameters.legs.cylinder_mass = 0.30 kg, piston_mass = 0.15 kg (1.5 x the
# defaults 0.20 kg and 0.10 kg of model/parameters.py LegParameters; tests/test_robustness.py checks the factor).
# Why: the legs' effective inertia adds to the top's in the rotation design (fmu/design/effective_inertia.py);
# real cylinders and pistons weigh what the vendor's catalogue says, not what the design assumed.
extends: ../paper_controlled_multibody.yaml
description: "Robustness: leg masses x1.5 (cylinder 0.30 kg, piston 0.15 kg)"
plant:
  parameters:
    legs: {cylinder_mass: 0.3, piston_mass: 0.15}
outputs:
  animation: false
