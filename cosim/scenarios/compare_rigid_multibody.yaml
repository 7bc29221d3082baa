# The controlled paper scenario on both plants with the paper's configuration (eq. 22 alone,
# designed for the bare top): the rigid plant of eq. (3) (massless legs) and the multibody
# plant (legs with mass and damping). The controller is the same on both, so what differs
# is what leg dynamics cause. Runs once per plant into rigid/ and multibody/ and writes comparison.json and
# comparison.png.
description: "Controlled paper scenario, rigid vs multibody"
duration: 170.0
compare: [rigid, multibody]
plant:
  parameters:
    payload: {mass: 6.5, ramp_time: 30.0}
base_motion:
  type: paper
  start: 40.0
  ramp_time: 5.0
controller:
  type: fmu
  configuration: paper  # the same controller on both plants, so their difference is leg dynamics alone
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: false
