# Robustness set, the workspace limit at the uncertainty set's hardest corner with the attitude riding first (reported;
# one case of ../../sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the
# controller ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with the fields below changed together. Animation off (keeps the run short).
#
# Varies: eq. (25) at 2x (as waves_x2.yaml) at the corner of heavy_undamped_x1p5_delay.yaml (10.1 kg supported,
# undamped, legs x0.5, one step of measurement delay), and the governor's priority set to the rotation (ws.priority 1).
# With the default priority the translation rides first and shears the legs, where the held load's geometric stiffness
# over the delay is unstable (the loop check at the governor's poses: fmu/DESIGN_NOTES.md, "Workspace management"); the
# same run with ws.priority 0 loses the top at 46 s. With the attitude riding first that check holds every corner, and
# this run shows it: the top rides in attitude, keeps its position, and no leg reaches a stop.
extends: ../paper_controlled_multibody.yaml
description: "Workspace limit: eq. (25) x2, 10.1 kg, undamped, legs x0.5, 1 step delay, the attitude riding first"
base_motion:
  translation_amplitude_mm: [0.0, 0.0, 10.0]
  rotation_amplitude_rad: [0.25, 0.5, 0.2]
plant:
  parameters:
    legs: {damping: 0, cylinder_mass: 0.1, piston_mass: 0.05}
    payload: {mass: 8.74}
realism:
  measurement_delay_steps: 1
controller:
  parameters: {ws.priority: 1}
outputs:
  animation: false
