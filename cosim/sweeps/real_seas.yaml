# Real seas: the main job (../scenarios/paper_controlled_multibody.yaml, configuration mechanism: the legs' damping,
# weight and inertia fed forward, the resonators following the deck-frequency estimate) on seas other than eq. (25) at
# its design frequencies, crossed with the feed-forwards' estimates (design values x0.5, x1, x1.5: the estimates off the
# plant; the adaptation of step 14 starts from them and the internal model carries what is left).
#
#   python cosim/sweep.py cosim/sweeps/real_seas.yaml --out runs/sweeps/real_seas --workers 1
#
# Cases: irregular seas (base_motion type sea_state: JONSWAP Hs 2.5 m, Tp 8 s, gamma 3.3, 135 deg off the bow through
# model.sea_state's ship-like response, 45 mm largest leg excursion, seeds 1-3), with the plant's leg masses and damping
# x1.5; eq. (25) plus a 1 s, 5 mm heave (a tone at 5 sigma_p, off every resonator line); the deck frequency sigma_p at
# -30 ... +40 % of the design (the controller's sigma_r stays the design's); the frequencies drifting linearly -8 % to
# +8 % and back over the run (base_motion.frequency_drift); the frequency and drift cases again with leg masses x1.5.
# Estimates axis: ff.damping, ff.cylinder_mass, ff.piston_mass, ff.cylinder_inertia, ff.piston_inertia scaled together
# (the FMU's start values of configuration mechanism: 2 N s/m, 0.2 kg, 0.1 kg and the thin-rod inertias of those masses).
name: real_seas
description: "Main job on irregular seas, off-design and drifting frequencies, a 1 s heave; the feed-forwards' estimates x0.5 / x1 / x1.5"
base: ../scenarios/paper_controlled_multibody.yaml
set:
  - {path: [controller, configuration], value: mechanism}
metrics: [rotation_attenuation, translation_attenuation, leg_force, end_stop_hits, saturated_samples, samples, window, translation_error, rotation]
plot_metrics: [rotation_attenuation, translation_attenuation]
worst: {metric: rotation_attenuation, lowest_is_worst: true, count: 12}
axes:
  - cases:
      - name: main
        labels: {varies: "main job (eq. 25 at the design frequencies)"}
      - name: sea_seed1
        labels: {varies: "irregular sea (sea_state defaults, seed 1)"}
        set:
          - {path: [base_motion], value: {type: sea_state, seed: 1}}
      - name: sea_seed2
        labels: {varies: "irregular sea (sea_state defaults, seed 2)"}
        set:
          - {path: [base_motion], value: {type: sea_state, seed: 2}}
      - name: sea_seed3
        labels: {varies: "irregular sea (sea_state defaults, seed 3)"}
        set:
          - {path: [base_motion], value: {type: sea_state, seed: 3}}
      - name: sea_seed1_legs_x1p5
        labels: {varies: "irregular sea seed 1, plant's leg masses and damping x1.5"}
        set:
          - {path: [base_motion], value: {type: sea_state, seed: 1}}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
          - {path: [plant, parameters, legs, damping], value: 3.0}
      - name: sea_seed2_legs_x1p5
        labels: {varies: "irregular sea seed 2, plant's leg masses and damping x1.5"}
        set:
          - {path: [base_motion], value: {type: sea_state, seed: 2}}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
          - {path: [plant, parameters, legs, damping], value: 3.0}
      - name: sea_seed3_legs_x1p5
        labels: {varies: "irregular sea seed 3, plant's leg masses and damping x1.5"}
        set:
          - {path: [base_motion], value: {type: sea_state, seed: 3}}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
          - {path: [plant, parameters, legs, damping], value: 3.0}
      - name: heave_1s
        labels: {varies: "eq. (25) plus a 1 s, 5 mm heave"}
        set:
          - {path: [base_motion, tones], value: [{axis: z, amplitude: 0.005, period_s: 1.0}]}
      - name: frequency_m30pct
        labels: {varies: "deck frequency -30 %"}
        set:
          - {path: [base_motion, sigma_p], value: 0.879645943005142}
      - name: frequency_m30pct_legs_x1p5
        labels: {varies: "deck frequency -30 %, leg masses x1.5"}
        set:
          - {path: [base_motion, sigma_p], value: 0.879645943005142}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
      - name: frequency_m10pct
        labels: {varies: "deck frequency -10 %"}
        set:
          - {path: [base_motion, sigma_p], value: 1.1309733552923256}
      - name: frequency_m10pct_legs_x1p5
        labels: {varies: "deck frequency -10 %, leg masses x1.5"}
        set:
          - {path: [base_motion, sigma_p], value: 1.1309733552923256}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
      - name: frequency_p10pct
        labels: {varies: "deck frequency +10 %"}
        set:
          - {path: [base_motion, sigma_p], value: 1.3823007675795091}
      - name: frequency_p10pct_legs_x1p5
        labels: {varies: "deck frequency +10 %, leg masses x1.5"}
        set:
          - {path: [base_motion, sigma_p], value: 1.3823007675795091}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
      - name: frequency_p20pct
        labels: {varies: "deck frequency +20 %"}
        set:
          - {path: [base_motion, sigma_p], value: 1.5079644737231006}
      - name: frequency_p20pct_legs_x1p5
        labels: {varies: "deck frequency +20 %, leg masses x1.5"}
        set:
          - {path: [base_motion, sigma_p], value: 1.5079644737231006}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
      - name: frequency_p40pct
        labels: {varies: "deck frequency +40 %"}
        set:
          - {path: [base_motion, sigma_p], value: 1.759291886010284}
      - name: frequency_p40pct_legs_x1p5
        labels: {varies: "deck frequency +40 %, leg masses x1.5"}
        set:
          - {path: [base_motion, sigma_p], value: 1.759291886010284}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
      - name: drift_up
        labels: {varies: "frequency drifting x0.92 to x1.08"}
        set:
          - {path: [base_motion, frequency_drift], value: [0.92, 1.08]}
      - name: drift_up_legs_x1p5
        labels: {varies: "frequency drifting x0.92 to x1.08, leg masses x1.5"}
        set:
          - {path: [base_motion, frequency_drift], value: [0.92, 1.08]}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
      - name: drift_down
        labels: {varies: "frequency drifting x1.08 to x0.92"}
        set:
          - {path: [base_motion, frequency_drift], value: [1.08, 0.92]}
      - name: drift_down_legs_x1p5
        labels: {varies: "frequency drifting x1.08 to x0.92, leg masses x1.5"}
        set:
          - {path: [base_motion, frequency_drift], value: [1.08, 0.92]}
          - {path: [plant, parameters, legs, cylinder_mass], value: 0.30}
          - {path: [plant, parameters, legs, piston_mass], value: 0.15}
  - grid:
      - name: estimates
        paths:
          - [controller, parameters, ff.damping]
          - [controller, parameters, ff.cylinder_mass]
          - [controller, parameters, ff.piston_mass]
          - [controller, parameters, ff.cylinder_inertia]
          - [controller, parameters, ff.piston_inertia]
        scale: [2.0, 0.2, 0.1, 1.6983911910179502e-4, 8.491955955089751e-05]
        values: [0.5, 1.0, 1.5]
