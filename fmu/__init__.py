"""Controller side: LMI synthesis, Python reference controller, the C FMI 2.0 FMU."""
