# Paper Fig. 3: the top platform carried by the moving base with the legs locked at their
# home length (DESIGN.md: under constant leg forces the mechanism has no stiffness, so the
# locked legs are the only meaningful "uncontrolled" baseline). Same payload, base motion
# and timing as the controlled scenarios, so the figures line up.
description: "Paper eq. (25) base motion, +6.5 kg, legs locked at home length (Fig. 3)"
duration: 170.0          # [s] payload ramped in over 30 s, waves from 40 s (5 s ramp), windows 2 x 50 s from 70 s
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
  type: uncontrolled
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: true
  fps: 15
