"""Controller side: its design (fmu.design: LMI synthesis, verification), Python reference controller, the C FMI 2.0 FMU."""
