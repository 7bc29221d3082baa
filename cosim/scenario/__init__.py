"""Scenario files: the schema (validated YAML, errors naming the file, field and value) and its resolution into a run's
parameters, plant, base motion and controller."""
