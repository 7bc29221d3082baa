# A metre-scale motion-compensated gangway base: the hexapod under an offshore walk-to-work gangway on a supply vessel.
#
# Where the numbers come from:
# - geometry: a 1.8 m top ring on a 2.8 m base ring (r_B / r_T ~ 1.5, the paper's anchor gaps), 2.4 m high; the top
#   (the gangway's slewing ring and pedestal) about 3.5 t, its inertia about that of a 2.2 m disc (m r^2 / 4, m r^2 / 2),
#   rounded up.
# - actuators: hydraulic cylinders, 63 mm bore at 210 bar (pi 0.0315^2 2.1e7 ~ 65 kN); we take a 60 kN limit and
#   +-0.9 m of stroke. A cylinder of that size weighs ~250 kg, its rod ~120 kg; the valve and the oil's flow losses give
#   ~1-5 kN s/m at the rod.
# - sea: sea state 5 (significant wave height ~3 m) on a ~80 m supply vessel with a 9 s peak period (0.7 rad/s): heave
#   ~0.5 m and surge and sway ~0.1 m at the gangway's foot, roll ~0.05 rad, pitch ~0.035 rad, yaw ~0.015 rad.
# - design uncertainty: up to 1.5 t on the top (the gangway's boom load, personnel and cargo, 5 t supported in all), the
#   valves' damping, leg masses +-20 %.
platform:
  gravity: 9.81
  home_position: [0.0, 0.0, 2.4]
  top: {mass: 3500.0, inertia: [3000.0, 3000.0, 5800.0], radius: 1.8, anchor_gap: 1.5708, thickness: 0.2}
  base: {radius: 2.8, anchor_gap: 0.5236, thickness: 0.25}
  legs: {cylinder_mass: 250.0, piston_mass: 120.0, damping: 3000.0, stroke: 0.9,
         force_limit: 60000.0, cylinder_radius: 0.15, piston_radius: 0.07}
sea:
  sigma_p: 0.6981317007977318          # 2 pi / 9 s: the sea's whole period 90 s, a multiple of T
  frequency_range: [0.488692, 0.977384]   # -30 % ... +40 % of sigma_p: the deck-frequency estimator's range
  translation_amplitude_m: [0.1, 0.1, 0.5]
  rotation_amplitude_rad: [0.05, 0.035, 0.015]
design:
  payload_max: 1500.0
  damping_range: [1500.0, 5000.0]
  leg_mass_factor: [0.8, 1.2]
