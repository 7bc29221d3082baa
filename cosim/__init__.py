"""Co-simulation of the Stewart-platform stabiliser: the master, the scenario files, the metrics, the outputs and campaigns.

The pipeline, in layers; a module imports only from its own layer and those above it (``tests/test_architecture.py``
checks it on the source, function-local imports included):

1. ``master``: the fixed-step loop between a plant and a controller (``Controller``, ``RunResult``).
2. ``fmu_check``, ``fmu_log``, ``fmu_controller``: the controller FMU checked (a list of problems), its log routed, and driven
   through fmpy.
3. ``run_record``, ``recorder``: a run's data (``RunRecord`` in memory, ``RunSeries`` streamed) and the observers that
   fill it, handing each chunk to the sinks they are given.
4. ``scenario/``: the scenario file's schema, its loading and its resolution into a run's objects.
5. ``metrics/``: the metric window, spectra, statistics and baseline; the reference and the streamed evaluation.
6. ``report/``: what a run writes: tables, the figures' envelope and plots, the animation, files written atomically.
7. ``execution/``: one scenario file run end to end (prepare, execute, outputs, failures, terminal summary, run folder).
8. ``campaign/``: sweeps and Monte Carlo campaigns over many cases (schema, spec, worker, cluster, results, robustness).
9. ``tools/``: the end-to-end benchmark and the recording of a run.
10. ``run``, ``sweep``, ``bench``, ``robustness``: the commands (thin wrappers over the layers above).
"""
