"""The wall times of a frontseat that owns the mission clock: how often it says the time (a
wall-time rate whatever the speed, so that its followers stay in step: ours, which also
measures the pace it keeps in `sim_frontseat/pacing.py`, and DUNE's bridge, which keeps real
time), and how long its last messages get to leave at the end."""

TICK_PERIOD_WALL_S = 0.05  # 20 Hz wall, whatever the speed
FLUSH_WALL_S = 0.3  # after the end, before the session closes
