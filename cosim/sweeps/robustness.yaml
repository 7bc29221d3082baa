# The robustness set (issue 10, item 5) as one sweep: the main job (../scenarios/paper_controlled_multibody.yaml:
# +6.5 kg unknown to the controller ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric
# windows 70-170 s, configuration mechanism) and each robustness case, the main job with ONE change. Why each change
# is there, and where its values come from, is said in the header of its single-run copy in
# ../scenarios/robustness/<case>.yaml (tests/test_sweep_files.py checks that every case here is exactly that file).
#
#   python cosim/sweep.py cosim/sweeps/robustness.yaml [--out runs/sweeps/robustness] [--workers 2]
#
# Columns: labels `set` (checked: what the controller must hold; reported: measured, not pass/fail) and `varies`;
# saturated_samples counts communication points with max |f_i_cmd| at the force limit (cosim/campaign/worker.py).
name: robustness
description: "Main job and the robustness set (one change each), configuration mechanism"
base: ../scenarios/paper_controlled_multibody.yaml
set:
  - {path: [controller, configuration], value: mechanism}
metrics: [rotation_attenuation, translation_attenuation, leg_force, end_stop_hits, saturated_samples, samples, window, translation_error, rotation]
plot_metrics: [rotation_attenuation, translation_attenuation, leg_force.peak_whole_run_N, saturated_samples]
worst: {metric: rotation_attenuation, lowest_is_worst: true, count: 12}
axes:
  - cases:
      - name: main
        labels: {set: checked, varies: "main job (damping 2 N s/m, legs x1, +6.5 kg)"}
      - name: damping_0
        labels: {set: checked, varies: "actuator damping 0 N s/m"}
        set: [{path: [plant, parameters, legs, damping], value: 0}]
      - name: damping_0p5
        labels: {set: checked, varies: "actuator damping 0.5 N s/m"}
        set: [{path: [plant, parameters, legs, damping], value: 0.5}]
      - name: damping_8
        labels: {set: checked, varies: "actuator damping 8 N s/m"}
        set: [{path: [plant, parameters, legs, damping], value: 8}]
      - name: leg_mass_x0p5
        labels: {set: checked, varies: "leg masses x0.5"}
        set:
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.10}
          - {path: [plant, parameters, legs, piston_mass], value: 0.05}
      - name: leg_mass_x1p5
        labels: {set: checked, varies: "leg masses x1.5"}
        set:
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
      - name: payload_0
        labels: {set: checked, varies: "payload 0 kg"}
        set: [{path: [plant, parameters, payload, mass], value: 0.0}]
      - name: delay_1_step
        labels: {set: checked, varies: "1 step (10 ms) measurement delay"}
        set: [{path: [realism, measurement_delay_steps], value: 1}]
      - name: actuator_lag_5ms
        labels: {set: checked, varies: "5 ms actuator lag"}
        set: [{path: [realism, actuator_time_constant], value: 0.005}]
      - name: measurement_noise
        labels: {set: reported, varies: "measurement noise (data-sheet levels)"}
        set:
          - path: [realism, noise]
            value:
              seed: 20251
              top_position_m: 6.0e-6
              top_rotation_rad: 3.0e-5
              top_velocity_m_s: 8.5e-4
              top_angular_velocity_rad_s: 1.7e-3
              base_position_m: 1.0e-4
              base_rotation_rad: 3.5e-4
      - name: frequency_off_2pct
        labels: {set: reported, varies: "deck frequency +2 % vs internal model"}
        set: [{path: [base_motion, sigma_p], value: 1.2817698026646356}]
      - name: irregular_sea
        labels: {set: reported, varies: "irregular sea (JONSWAP, ship-like)"}
        set:
          - {path: [base_motion], value: {type: csv, path: ../scenarios/robustness/irregular_sea.csv}}
          - {path: [metrics, settling_time], value: 40.0}
