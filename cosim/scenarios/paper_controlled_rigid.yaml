# Paper Fig. 4 and 5 on the paper's rigid-body plant, eq. (3): the same timeline as
# paper_controlled_multibody.yaml (payload ramped in over 30 s, waves from 40 s, windows
# 70-170 s). The rigid plant has massless, undamped legs (eq. 3) and keeps its default RK4
# substep (10 ms: the forces are held and nothing is stiff).
description: "Paper eq. (25) base motion, +6.5 kg, decoupled controller FMU, rigid plant of eq. (3) (Fig. 4, 5)"
duration: 170.0
plant:
  type: rigid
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
  configuration: paper  # eq. (22) alone, designed for the paper's bare top
master:
  communication_step: 0.01
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: true
  fps: 15
