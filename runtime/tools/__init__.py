"""The tools around the framework: MCAP record and replay, `auv topics`, schema export.

They know the AUV topic table; the framework below them does not."""
