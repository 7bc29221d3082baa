# Paper Fig. 4 and 5 on the leg-dynamics (Pinocchio closed-chain) plant: +6.5 kg unknown
# to the controller, ramped in linearly over the first 30 s (a 5 s ramp sags the top 76 mm,
# past the +-60 mm stroke; 30 s keeps the sag at a 14 mm plateau), settled before the waves
# start at 40 s (ramped in over 5 s); then 2 whole 50 s periods of eq. (25) after 25 s of
# settling (windows 70-170 s).
description: "Paper eq. (25) base motion, +6.5 kg, decoupled controller FMU, multibody plant (Fig. 4, 5)"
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
  configuration: mechanism  # designed on the mechanism (rotation internal model, per-axis gains)
master:
  communication_step: 0.01
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: true
  fps: 15
