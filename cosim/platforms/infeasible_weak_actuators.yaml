# A platform that cannot work: the antenna stabiliser (antenna_stabiliser.yaml) with actuators of the 30 N class, far
# too weak for its 25 kg top. The top and payload alone weigh (25 + 8) kg x 9.81 m/s^2 ~ 324 N, ~54 N a leg before the
# legs' own weight and the legs' slant; the design tool must refuse it before synthesis, naming legs.force_limit and the
# force needed.
platform:
  gravity: 9.81
  home_position: [0.0, 0.0, 0.35]
  top: {mass: 25.0, inertia: [0.8, 0.8, 1.5], radius: 0.25, anchor_gap: 1.5708, thickness: 0.02}
  base: {radius: 0.35, anchor_gap: 0.5236, thickness: 0.025}
  legs: {cylinder_mass: 1.5, piston_mass: 0.5, damping: 25.0, stroke: 0.08,
         force_limit: 30.0, cylinder_radius: 0.03, piston_radius: 0.012}
sea:
  sigma_p: 0.8975979010256552          # 2 pi / 7 s
  translation_amplitude_m: [0.01, 0.01, 0.03]
  rotation_amplitude_rad: [0.08, 0.05, 0.02]
design:
  payload_max: 8.0
  damping_range: [10.0, 50.0]
  leg_mass_factor: [0.8, 1.2]
