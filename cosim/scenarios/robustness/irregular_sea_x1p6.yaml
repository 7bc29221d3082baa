# Robustness set, workspace limit (reported; one case of ../../sweeps/robustness.yaml, which runs them all: python
# cosim/sweep.py cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the
# controller ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with the robustness set's irregular sea (irregular_sea.yaml) scaled: the fields below. Animation off (keeps the run short).
#
# Varies: the irregular sea (seed 1) 1.6 times bigger (base_motion.scale): the legs would need 71 mm of the 60 mm stroke
# (119 %; at 1.5x it would be 112 %, under the 115 % the workspace management is shown at).
# The controller's workspace management (fmu/CONTROLLER.md, step 0) lets the top ride partly with the deck instead of the
# legs reaching their stops; with the default priority the translation rides first and the attitude stays compensated.
extends: ../paper_controlled_multibody.yaml
description: "Workspace limit: the irregular sea (seed 1) at 1.6x, 119 % of the stroke"
base_motion:
  type: csv
  path: irregular_sea.csv
  scale: 1.6
metrics:
  settling_time: 40.0  # 30 s payload ramp + 40 s = 70 s, as in the main job
outputs:
  animation: false
