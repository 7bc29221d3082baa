# The feed-forwards of the legs' dynamics on the main job (../scenarios/paper_controlled_multibody.yaml, configuration
# mechanism, where the legs' damping, weight and inertia are all fed forward with the plant's own leg estimates):
# each switched off in turn, all off, and the weight's estimates off by x0.5 / x1.5, each set as the FMU's parameters.
#
#   python cosim/sweep.py cosim/sweeps/feed_forward.yaml [--out runs/sweeps/feed_forward] [--workers 2]
#   python -m cosim.tools.results                      # runs it with the rest of cosim/RESULTS.md's tables
name: feed_forward
description: "Main job with the legs' feed-forwards switched off one by one"
base: ../scenarios/paper_controlled_multibody.yaml
metrics: [rotation_attenuation, translation_attenuation, leg_force, end_stop_hits, saturated_samples, samples, translation_error, rotation]
worst: {metric: rotation_attenuation, lowest_is_worst: true, count: 7}
axes:
  - cases:
      - {name: shipped, labels: {varies: "damping, weight and inertia (as shipped)"}}
      - name: no_inertia
        labels: {varies: "damping and weight (ff.leg_inertia false)"}
        set: [{path: [controller, parameters, ff.leg_inertia], value: false}]
      - name: no_damping
        labels: {varies: "weight and inertia (ff.damping 0)"}
        set: [{path: [controller, parameters, ff.damping], value: 0.0}]
      - name: weight_x0p5
        labels: {varies: "all three, the weight's leg masses x0.5 (ff.cylinder_mass 0.1, ff.piston_mass 0.05)"}
        set: [{path: [controller, parameters, ff.cylinder_mass], value: 0.1}, {path: [controller, parameters, ff.piston_mass], value: 0.05}]
      - name: weight_x1p5
        labels: {varies: "all three, the weight's leg masses x1.5 (ff.cylinder_mass 0.3, ff.piston_mass 0.15)"}
        set: [{path: [controller, parameters, ff.cylinder_mass], value: 0.3}, {path: [controller, parameters, ff.piston_mass], value: 0.15}]
      - name: none
        labels: {varies: "none (ff.damping 0, leg masses 0, ff.leg_inertia false)"}
        set:
          - {path: [controller, parameters, ff.damping], value: 0.0}
          - {path: [controller, parameters, ff.cylinder_mass], value: 0.0}
          - {path: [controller, parameters, ff.piston_mass], value: 0.0}
          - {path: [controller, parameters, ff.leg_inertia], value: false}
