"""The asyncio runtime every auv-backseat process uses: the typed Zenoh bus, the mission
clock, logging, the service lifecycle, the launcher and the `auv` command line."""
