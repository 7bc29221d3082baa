"""Developer tools beside the pipeline: the end-to-end benchmark and the recording of the FMU's inputs for the tests."""
