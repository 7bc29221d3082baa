# A laboratory micro-hexapod: a 0.25 kg top carrying a small camera or inertial sensor on a ship model in a wave
# tank, the paper's experiment at bench scale.
#
# Where the numbers come from:
# - geometry: a 40 mm top ring on a 56 mm base ring (the r_B / r_T = 1.4 and anchor gaps of the paper's co-author's
#   later hexapod), 60 mm high; the top an aluminium disc of about 0.25 kg (I = m r^2 / 4 about x and y, m r^2 / 2 about z
#   for a 50 mm radius).
# - actuators: moving-coil (voice-coil) linear actuators of the 2-5 N continuous-force class with a +-5 mm to +-12 mm
#   stroke; we take 4 N and +-10 mm. Their coil and rod masses are grams to tens of grams. Driven in current (force)
#   control the driver cancels the coil's back-EMF; what damping remains is the bearings' and the eddy currents',
#   ~0.1-0.5 N s/m.
# - sea: a 1:17 Froude-scaled ship model in a wave tank. Froude scaling keeps angles, divides lengths by 17 and
#   multiplies frequencies by sqrt(17) ~ 4.1: a full-scale sea state 3 (heave ~0.085 m, roll ~0.03 rad at a peak
#   period of ~10 s, 0.6 rad/s) becomes 5 mm of heave at 0.8 pi = 2.51 rad/s.
# - controller: sampled at 200 Hz (5 ms), as bench hexapod controllers easily run; the wave-tank sea is twice the paper's
#   frequency.
# - design uncertainty: a payload up to 0.15 kg (a small camera and its mount), the bearings' damping from new to worn,
#   leg masses +-25 %.
platform:
  gravity: 9.81
  home_position: [0.0, 0.0, 0.06]
  top: {mass: 0.25, inertia: [1.6e-4, 1.6e-4, 3.1e-4], radius: 0.04, anchor_gap: 1.5708, thickness: 0.004}
  base: {radius: 0.056, anchor_gap: 0.5236, thickness: 0.005}
  controller: {sample_period: 0.005}   # 200 Hz: a bench controller's rate; at 10 ms the 2.5 rad/s sea's rotation is attenuated ~800x
  legs: {cylinder_mass: 0.02, piston_mass: 0.008, damping: 0.2, stroke: 0.010,
         force_limit: 4.0, cylinder_radius: 0.004, piston_radius: 0.0025}
sea:
  sigma_p: 2.5132741228718345          # 0.8 pi: the sea's whole period (10 fundamentals) 25 s, a multiple of T
  frequency_range: [2.261947, 3.518584]   # -10 % ... +40 % of sigma_p: stewart-design refuses -30 % (the loop frozen at 0.85 sigma_p or below is unstable with the delay at the lightest mass)
  translation_amplitude_m: [0.0, 0.0, 0.005]
  rotation_amplitude_rad: [0.03, 0.02, 0.01]
design:
  payload_max: 0.15
  damping_range: [0.1, 0.5]
  leg_mass_factor: [0.75, 1.25]
