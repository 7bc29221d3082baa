# Robustness set, workspace limit (reported; `python -m cosim.robustness` runs them all): a copy of the main job
# (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller ramped in over 30 s, eq. (25) waves from
# t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration mechanism) with ONE change, named below.
# Plots on, animation off (keeps the run short).
#
# Varies: eq. (25) at 1.5x its amplitudes (heave and rotation): beyond the 60 mm stroke.
# The controller's workspace management (fmu/CONTROLLER.md, step 0) lets the top ride partly with the deck instead of the
# legs reaching their stops; with the default priority the translation rides first and the attitude stays compensated.
description: "Workspace limit: eq. (25) at 1.5x"
duration: 170.0
plant:
  type: multibody
  parameters:
    payload: {mass: 6.5, ramp_time: 30.0}
base_motion:
  type: paper
  translation_amplitude_mm: [0.0, 0.0, 7.5]
  rotation_amplitude_rad: [0.1875, 0.375, 0.15]
  start: 40.0
  ramp_time: 5.0
controller:
  type: fmu
  configuration: mechanism  # stated explicitly: the set is for the mechanism-designed controller
master:
  communication_step: 0.01
metrics:
  settling_time: 25.0
outputs:
  plots: true
  animation: false
