"""Co-simulation master, scenario schema and outputs."""
