# The robustness set, the one runner of it: the main job (../scenarios/paper_controlled_multibody.yaml: +6.5 kg
# unknown to the controller ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows
# 70-170 s, configuration mechanism) and each robustness case, the main job with ONE change: the case's scenario file
# ../scenarios/robustness/<case>.yaml extends the main job, holds only the fields it changes, and says in its header why
# the change is there and where its values come from (each also runs alone: python cosim/run.py FILE).
#
#   python cosim/sweep.py cosim/sweeps/robustness.yaml [--out runs/sweeps/robustness] [--workers 2]
#   python -m cosim.robustness [--out DIR] [--duration S]   # the same sweep, then the report robustness.md
#
# Columns: labels `set` (checked: what the controller must hold; reported: measured, not pass/fail) and `varies`;
# saturated_samples counts communication points with max |f_i_cmd| at the force limit (cosim/metrics/statistics.py).
name: robustness
description: "Main job and the robustness set (one change each), configuration mechanism"
base: ../scenarios/paper_controlled_multibody.yaml
metrics: [rotation_attenuation, translation_attenuation, leg_force, end_stop_hits, saturated_samples, samples, window, translation_error, rotation, governor]
plot_metrics: [rotation_attenuation, translation_attenuation, leg_force.peak_whole_run_N, saturated_samples]
worst: {metric: rotation_attenuation, lowest_is_worst: true, count: 20}
axes:
  - cases:
      - {name: main, labels: {set: checked, varies: "main job (damping 2 N s/m, legs x1, +6.5 kg)"}}
      - {name: damping_0, labels: {set: checked, varies: "actuator damping 0 N s/m"}, scenario: ../scenarios/robustness/damping_0.yaml}
      - {name: damping_0p5, labels: {set: checked, varies: "actuator damping 0.5 N s/m"}, scenario: ../scenarios/robustness/damping_0p5.yaml}
      - {name: damping_8, labels: {set: checked, varies: "actuator damping 8 N s/m"}, scenario: ../scenarios/robustness/damping_8.yaml}
      - {name: leg_mass_x0p5, labels: {set: checked, varies: "leg masses x0.5"}, scenario: ../scenarios/robustness/leg_mass_x0p5.yaml}
      - {name: leg_mass_x1p5, labels: {set: checked, varies: "leg masses x1.5"}, scenario: ../scenarios/robustness/leg_mass_x1p5.yaml}
      - {name: payload_0, labels: {set: checked, varies: "payload 0 kg"}, scenario: ../scenarios/robustness/payload_0.yaml}
      - {name: delay_1_step, labels: {set: checked, varies: "1 step (10 ms) measurement delay"}, scenario: ../scenarios/robustness/delay_1_step.yaml}
      - {name: actuator_lag_5ms, labels: {set: checked, varies: "5 ms actuator lag"}, scenario: ../scenarios/robustness/actuator_lag_5ms.yaml}
      - {name: measurement_noise, labels: {set: reported, varies: "measurement noise (data-sheet levels)"}, scenario: ../scenarios/robustness/measurement_noise.yaml}
      - {name: measurement_noise_delay, labels: {set: reported, varies: "measurement noise plus 1 step of delay"}, scenario: ../scenarios/robustness/measurement_noise_delay.yaml}
      - {name: frequency_off_2pct, labels: {set: reported, varies: "deck frequency +2 % vs internal model"}, scenario: ../scenarios/robustness/frequency_off_2pct.yaml}
      - {name: irregular_sea, labels: {set: reported, varies: "irregular sea (JONSWAP, ship-like)"}, scenario: ../scenarios/robustness/irregular_sea.yaml}
      - {name: waves_x1p2, labels: {set: reported, varies: "eq. (25) x1.2 (workspace limit)"}, scenario: ../scenarios/robustness/waves_x1p2.yaml}
      - {name: waves_x1p5, labels: {set: reported, varies: "eq. (25) x1.5 (workspace limit)"}, scenario: ../scenarios/robustness/waves_x1p5.yaml}
      - {name: waves_x2, labels: {set: reported, varies: "eq. (25) x2 (workspace limit)"}, scenario: ../scenarios/robustness/waves_x2.yaml}
      - {name: rotation_only_x2, labels: {set: reported, varies: "eq. (25) rotation alone x2 (workspace limit)"}, scenario: ../scenarios/robustness/rotation_only_x2.yaml}
      - {name: irregular_sea_x1p6, labels: {set: reported, varies: "irregular sea x1.6, 119 % of the stroke"}, scenario: ../scenarios/robustness/irregular_sea_x1p6.yaml}
      - {name: heave_1s, labels: {set: reported, varies: "eq. (25) plus a 1 s, 5 mm heave (95 % of the stroke)"}, scenario: ../scenarios/robustness/heave_1s.yaml}
      - {name: heavy_undamped_x1p5_delay, labels: {set: reported, varies: "eq. (25) x1.5, 10.1 kg, undamped, legs x0.5, 1 step delay"}, scenario: ../scenarios/robustness/heavy_undamped_x1p5_delay.yaml}
      - {name: heavy_undamped_x2_delay_rotation_first, labels: {set: reported, varies: "eq. (25) x2, 10.1 kg, undamped, legs x0.5, 1 step delay, attitude rides first"}, scenario: ../scenarios/robustness/heavy_undamped_x2_delay_rotation_first.yaml}
