"""The mission application: `auv run`, configuring services from a scenario, listening
to the mission, its report, coverage and map. Built on the framework, above it."""
