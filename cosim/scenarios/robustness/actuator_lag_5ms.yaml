# Robustness set (issue 10, item 5; `python -m cosim.robustness` runs them all): a copy of the main job
# (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller ramped in over 30 s, eq. (25) waves from
# t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration mechanism) with ONE change, named below.
# Plots on, animation off (keeps the run short). The controller FMU's gains are the committed design
# (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the controller.
#
# Varies: a 5 ms first-order lag between the FMU's force command and the force on the plant
# (realism.actuator_time_constant = 0.005 s). Why: an electric actuator's current loop and drive are not
# instantaneous; 5 ms is half a sample period T = 10 ms.
description: "Robustness: 5 ms first-order actuator lag"
duration: 170.0
plant:
  type: multibody
  parameters:
    payload: {mass: 6.5, ramp_time: 30.0}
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
realism:
  actuator_time_constant: 0.005
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: false
