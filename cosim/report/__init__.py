"""What a run writes for people and other tools: the time-series and summary tables, the plots (from a min/max envelope)
and the Meshcat animation."""
