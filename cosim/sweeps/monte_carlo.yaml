# Monte Carlo of the main job (../scenarios/paper_controlled_multibody.yaml, configuration mechanism, 170 s, metric
# windows 70-170 s): 500 cases, each with payload, actuator damping, leg masses and measurement noise drawn at random
# (independently, seed 2026). The controller's gains are the committed design at the default parameters: every draw
# is a plant the controller does not know.
#
#   python cosim/sweep.py cosim/sweeps/monte_carlo.yaml [--out runs/sweeps/monte_carlo] [--workers 2] [--duration S]
#
# Ranges: payload 0-10 kg (the paper's 6.5 kg inside); damping 0-8 N s/m (the robustness set's extremes); leg masses
# x0.5-x1.5 (cylinder 0.2 kg, piston 0.1 kg at x1; both scaled by one factor); noise x0-x2 of the data-sheet levels
# of ../scenarios/robustness/measurement_noise.yaml (every channel by one factor; the noise seed fixed, so cases differ
# by the level only). cosim/RESULTS.md, "Campaigns", shows this sweep's table and plots
# (python -m cosim.tools.results --monte-carlo writes them).
name: monte_carlo
description: "Monte Carlo: payload, actuator damping, leg masses, measurement noise (500 cases, configuration mechanism)"
base: ../scenarios/paper_controlled_multibody.yaml
set:
  - {path: [controller, configuration], value: mechanism}
  - {path: [realism, noise, seed], value: 20251}
metrics: [rotation_attenuation, translation_attenuation, leg_force, end_stop_hits, saturated_samples, samples, window, translation_error, rotation]
plot_metrics: [rotation_attenuation, translation_attenuation, leg_force.peak_whole_run_N, saturated_samples]
worst: {metric: rotation_attenuation, lowest_is_worst: true, count: 10}
axes:
  - random:
      seed: 2026
      count: 500
      variables:
        - {name: payload_kg, path: [plant, parameters, payload, mass], distribution: uniform, low: 0.0, high: 10.0}
        - {name: damping_N_s_m, path: [plant, parameters, legs, damping], distribution: uniform, low: 0.0, high: 8.0}
        - name: leg_mass_scale
          paths: [[plant, parameters, legs, cylinder_mass], [plant, parameters, legs, piston_mass]]
          scale: [0.20, 0.10]
          distribution: uniform
          low: 0.5
          high: 1.5
        - name: noise_scale
          paths:
            - [realism, noise, top_position_m]
            - [realism, noise, top_rotation_rad]
            - [realism, noise, top_velocity_m_s]
            - [realism, noise, top_angular_velocity_rad_s]
            - [realism, noise, base_position_m]
            - [realism, noise, base_rotation_rad]
          scale: [6.0e-6, 3.0e-5, 8.5e-4, 1.7e-3, 1.0e-4, 3.5e-4]
          distribution: uniform
          low: 0.0
          high: 2.0
