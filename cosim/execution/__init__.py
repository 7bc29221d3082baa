"""Running a scenario: prepare the plant and controller, step the master, evaluate and write into a run folder that is
swapped in only when complete."""
