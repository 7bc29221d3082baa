# Robustness set (issue 10, item 5; `python -m cosim.robustness` runs them all): a copy of the main job
# (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller ramped in over 30 s, eq. (25) waves from
# t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration mechanism) with ONE change, named below.
# Plots on, animation off (keeps the run short). The controller FMU's gains are the committed design
# (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the controller.
#
# Varies: actuator damping plant.parameters.legs.damping = 0 N s/m (the main job: 2 N s/m, the default of
# model/parameters.py LegParameters.damping). Why: no viscous damping in the actuators at all: the loop must not
# rely on the plant's own damping. The rotation design counts the actuators' damping in its plant model
# (model/parameters.py RotationDesign), so this is that model's error.
description: "Robustness: actuator damping 0 N s/m (main job 2 N s/m)"
duration: 170.0
plant:
  type: multibody
  parameters:
    payload: {mass: 6.5, ramp_time: 30.0}
    legs: {damping: 0}
base_motion:
  type: paper
  translation_amplitude_mm: [0.0, 0.0, 5.0]
  rotation_amplitude_rad: [0.125, 0.25, 0.1]
  start: 40.0
  ramp_time: 5.0
controller:
  type: fmu
  configuration: mechanism  # stated explicitly: the set is for the mechanism-designed controller
master:
  communication_step: 0.01
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: false
