"""`auv campaign`: many seeded missions on Dask, each an isolated `auv run` scored in truth,
into one table and a summary."""
