"""Campaigns of many runs on Dask: the sweep file's schema, its expansion into cases, the workers, the cluster, the
results table and plots, and the robustness set."""
