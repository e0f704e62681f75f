"""The recorder: every message on the vehicle's topics into an MCAP file."""
