# Robustness set, workspace limit (reported; one case of ../../sweeps/robustness.yaml, which runs them all: python
# cosim/sweep.py cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the
# controller ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short).
#
# Varies: eq. (25) at 1.2x its amplitudes (heave and rotation): beyond the 60 mm stroke.
# The controller's workspace management (fmu/CONTROLLER.md, step 0) lets the top ride partly with the deck instead of the
# legs reaching their stops; with the default priority the translation rides first and the attitude stays compensated.
extends: ../paper_controlled_multibody.yaml
description: "Workspace limit: eq. (25) at 1.2x"
base_motion:
  translation_amplitude_mm: [0.0, 0.0, 6.0]
  rotation_amplitude_rad: [0.15, 0.3, 0.12]
outputs:
  animation: false
