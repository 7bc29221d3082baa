# Robustness set, workspace limit (reported; one case of ../../sweeps/robustness.yaml, which runs them all: python
# cosim/sweep.py cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the
# controller ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short).
#
# Varies: eq. (25) plus a 1 s, 5 mm heave (a tone at 5 sigma_p, off every resonator line; also a case of
# ../../sweeps/real_seas.yaml). The legs need 95 % of the stroke: a short fast wave, not a large one, so the workspace
# management (fmu/CONTROLLER.md, step 0) must not take it for one.
extends: ../paper_controlled_multibody.yaml
description: "Workspace limit: eq. (25) plus a 1 s, 5 mm heave"
base_motion:
  tones: [{axis: z, amplitude: 0.005, period_s: 1.0}]
outputs:
  animation: false
