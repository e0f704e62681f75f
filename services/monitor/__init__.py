"""The remote monitor: watches a vehicle over Zenoh, read-only, and shows it live."""
