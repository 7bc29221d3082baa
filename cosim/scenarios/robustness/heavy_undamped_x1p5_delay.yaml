# Robustness set, the workspace limit at the uncertainty set's hardest corner (reported; one case of
# ../../sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration mechanism)
# with the fields below changed together. Animation off (keeps the run short).
#
# Varies: eq. (25) at 1.5x (as waves_x1p5.yaml), the loop check's heaviest supported mass (payload 8.74 kg, 10.1 kg with
# the top), undamped actuators, leg masses x0.5 and one communication step of measurement delay: at the governed poses
# the held load's geometric stiffness acts on the top's motion over the delay (fmu/DESIGN_NOTES.md, "The held load's
# geometric stiffness and step 6's hold pose").
extends: ../paper_controlled_multibody.yaml
description: "Workspace limit: eq. (25) x1.5, payload 8.74 kg, undamped, legs x0.5, 1 step of delay"
base_motion:
  translation_amplitude_mm: [0.0, 0.0, 7.5]
  rotation_amplitude_rad: [0.1875, 0.375, 0.15]
plant:
  parameters:
    legs: {damping: 0, cylinder_mass: 0.1, piston_mass: 0.05}
    payload: {mass: 8.74}
realism:
  measurement_delay_steps: 1
outputs:
  animation: false
