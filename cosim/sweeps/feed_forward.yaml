# The feed-forwards of the legs' dynamics on the main job (../scenarios/paper_controlled_multibody.yaml, configuration
# mechanism, where both are off): the legs' gravity from leg-mass estimates (the plant's own, and x0.5 / x1.5 of
# them), the actuators' damping from the base's twist inputs, and both, each set as the FMU's parameters.
#
#   python cosim/sweep.py cosim/sweeps/feed_forward.yaml [--out runs/sweeps/feed_forward] [--workers 2]
#   python -m cosim.tools.results                      # runs it with the rest of cosim/RESULTS.md's tables
name: feed_forward
description: "Main job with the legs' gravity and damping feed-forwards switched on"
base: ../scenarios/paper_controlled_multibody.yaml
metrics: [rotation_attenuation, translation_attenuation, leg_force, end_stop_hits, saturated_samples, samples, translation_error, rotation]
worst: {metric: rotation_attenuation, lowest_is_worst: true, count: 6}
axes:
  - cases:
      - {name: none, labels: {varies: "no feed-forward (as shipped)"}}
      - name: gravity
        labels: {varies: "legs' gravity, the plant's leg masses (ff.cylinder_mass 0.2, ff.piston_mass 0.1)"}
        set: [{path: [controller, parameters, ff.cylinder_mass], value: 0.2}, {path: [controller, parameters, ff.piston_mass], value: 0.1}]
      - name: gravity_x0p5
        labels: {varies: "legs' gravity, estimates x0.5"}
        set: [{path: [controller, parameters, ff.cylinder_mass], value: 0.1}, {path: [controller, parameters, ff.piston_mass], value: 0.05}]
      - name: gravity_x1p5
        labels: {varies: "legs' gravity, estimates x1.5"}
        set: [{path: [controller, parameters, ff.cylinder_mass], value: 0.3}, {path: [controller, parameters, ff.piston_mass], value: 0.15}]
      - name: damping
        labels: {varies: "damping (ff.damping 2.0, base_twist_source 2)"}
        set: [{path: [controller, parameters, ff.damping], value: 2.0}, {path: [controller, parameters, base_twist_source], value: 2}]
      - name: both
        labels: {varies: "both (leg masses and damping as above)"}
        set:
          - {path: [controller, parameters, ff.cylinder_mass], value: 0.2}
          - {path: [controller, parameters, ff.piston_mass], value: 0.1}
          - {path: [controller, parameters, ff.damping], value: 2.0}
          - {path: [controller, parameters, base_twist_source], value: 2}
