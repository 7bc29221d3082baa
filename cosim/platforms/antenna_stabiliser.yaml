# A decimetre-scale stabiliser for a ship's satellite-communication antenna (a 0.6 m VSAT dish with its mount) on a
# coastal vessel's mast.
#
# Where the numbers come from:
# - geometry: a 0.25 m top ring on a 0.35 m base ring (r_B / r_T = 1.4, the paper's anchor gaps), 0.35 m high; the top
#   with the dish and its feed about 25 kg (the dish's mass sits close to the top plate, so its inertia is about that of
#   a 0.35 m disc: m r^2 / 4 and m r^2 / 2, rounded up for the feed arm).
# - actuators: 24 V ball-screw electric linear actuators of the 500-2000 N class, +-50 mm to +-100 mm of stroke; we
#   take 800 N and +-80 mm. A motor with its screw weighs 1-2 kg, the rod about half a kilogram. Driven in current
#   (force) control the driver cancels the motor's back-EMF; the screw's and the seals' viscous friction leave
#   ~10-50 N s/m at the rod.
# - sea: sea state 3-4 on a 30-50 m vessel with a 7 s peak period (0.9 rad/s): roll ~0.08 rad, pitch ~0.05 rad, yaw
#   ~0.02 rad, the mast's heave and sway of a few centimetres after the ship's motion is referred to the stabiliser's
#   base.
# - design uncertainty: up to 8 kg more on the top (ice, a radome), the friction over temperature and wear, leg
#   masses +-20 %.
platform:
  gravity: 9.81
  home_position: [0.0, 0.0, 0.35]
  top: {mass: 25.0, inertia: [0.8, 0.8, 1.5], radius: 0.25, anchor_gap: 1.5708, thickness: 0.02}
  base: {radius: 0.35, anchor_gap: 0.5236, thickness: 0.025}
  legs: {cylinder_mass: 1.5, piston_mass: 0.5, damping: 25.0, stroke: 0.08,
         force_limit: 800.0, cylinder_radius: 0.03, piston_radius: 0.012}
sea:
  sigma_p: 0.8975979010256552          # 2 pi / 7 s: the sea's whole period 70 s, a multiple of T
  frequency_range: [0.628319, 1.256637]   # -30 % ... +40 % of sigma_p: the deck-frequency estimator's range
  translation_amplitude_m: [0.01, 0.01, 0.03]
  rotation_amplitude_rad: [0.08, 0.05, 0.02]
design:
  payload_max: 8.0
  damping_range: [10.0, 50.0]
  leg_mass_factor: [0.8, 1.2]
