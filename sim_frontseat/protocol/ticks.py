"""How often a frontseat that owns the mission clock says the time: a wall-time rate whatever
the speed, so that its followers stay in step (ours, which also measures the pace it keeps, in
`sim_frontseat/pacing.py`, and DUNE's bridge, which keeps real time)."""

TICK_PERIOD_WALL_S = 0.05  # 20 Hz wall, whatever the speed
