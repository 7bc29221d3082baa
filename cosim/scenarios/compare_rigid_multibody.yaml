# The controlled paper scenario on both plants: the rigid plant of eq. (3) (massless legs,
# what the controller was designed on) and the multibody plant (legs with mass and
# damping). Runs once per plant into rigid/ and multibody/ and writes comparison.json and
# comparison.png: what differs is what leg dynamics cause.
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
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: false
