# The paper's laboratory hexapod (Table I) with the project's documented choices (DESIGN.md: base ring, leg masses,
# damping, stroke, force limit) and the paper's sea (eq. 25 at sigma_p = 0.4 pi rad/s, followed over the shipped
# estimator's range 0.7-1.4 sigma_p). Its design section fixes the D-region the shipped design uses (alpha 0.5 1/s,
# rho 80 rad/s, theta 70 deg) and the uncertainty set the shipped
# gains were checked over (+6.5 kg payload, damping 0-8 N s/m, leg masses x0.5-1.5, one sample of delay, a 5 ms lag).
#
#   stewart-design cosim/platforms/paper.yaml --out /tmp/paper     # reproduces fmu/design/gains.json
#   python cosim/run.py /tmp/paper/main.yaml                       # the main job
platform:
  gravity: 9.85
  home_position: [0.0, 0.0, 0.180]
  top: {mass: 1.36, inertia: [1.705e-4, 1.705e-4, 3.408e-4], radius: 0.125, anchor_gap: 1.5707963267948966, thickness: 0.010}
  base: {radius: 0.175, anchor_gap: 0.5235987755982988, thickness: 0.012}
  legs: {cylinder_mass: 0.20, piston_mass: 0.10, damping: 2.0, stroke: 0.060,
         force_limit: 200.0, cylinder_radius: 0.014, piston_radius: 0.008}
  controller: {sample_period: 0.01}
sea:
  sigma_p: 1.2566370614359172          # 0.4 pi
  translation_amplitude_m: [0.0, 0.0, 0.005]
  rotation_amplitude_rad: [0.125, 0.25, 0.1]
  frequency_range: [0.879645943005142, 1.759291886010284]   # 0.7 ... 1.4 sigma_p: the shipped estimator's range
design:
  payload_max: 6.5
  damping_range: [0.0, 8.0]
  leg_mass_factor: [0.5, 1.5]
  payload_ramp_time: 30.0
  actuator_time_constant: 0.005
  delay_steps: 1
  alpha: 0.5
  rho: 80.0
  theta: 1.2217304763960306            # 70 deg
