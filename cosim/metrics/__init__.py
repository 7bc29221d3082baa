"""Figures of merit of a run: the metric window, the reference evaluation on a whole record and the streamed one
accumulated step by step, the uncontrolled baseline and the attenuations against it."""
