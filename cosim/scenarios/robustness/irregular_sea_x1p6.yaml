# Robustness set, workspace limit (reported; `python -m cosim.robustness` runs them all): the robustness set's irregular
# sea (irregular_sea.yaml: irregular_sea.csv, a JONSWAP sea through a ship-like response, scaled so that the top held at
# home needs 45 mm of leg travel; +6.5 kg ramped in over 30 s, configuration mechanism, metric windows 70-170 s) with
# ONE change, named below. Plots on, animation off (keeps the run short).
#
# Varies: the irregular sea (seed 1) 1.6 times bigger (base_motion.scale): the legs would need 71 mm of the 60 mm stroke
# (119 %; at 1.5x it would be 112 %, under the 115 % the workspace management is shown at).
# The controller's workspace management (fmu/CONTROLLER.md, step 0) lets the top ride partly with the deck instead of the
# legs reaching their stops; with the default priority the translation rides first and the attitude stays compensated.
description: "Workspace limit: the irregular sea (seed 1) at 1.6x, 119 % of the stroke"
duration: 170.0
plant:
  type: multibody
  parameters:
    payload: {mass: 6.5, ramp_time: 30.0}
base_motion:
  type: csv
  path: irregular_sea.csv
  scale: 1.6
controller:
  type: fmu
  configuration: mechanism  # stated explicitly: the set is for the mechanism-designed controller
master:
  communication_step: 0.01
metrics:
  settling_time: 40.0  # 30 s payload ramp + 40 s = 70 s, as in the main job
outputs:
  plots: true
  animation: false
