"""The clock owner's ticks: a wall-time rate, and the pace really kept, from hand-fed times."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim_frontseat.pacing import TickPacer


def test_ticks_keep_a_wall_rate_whatever_mission_time_does():
    p = TickPacer(wall_s=0.0, t_s=0.0)
    due = [w / 100 for w in range(1, 201) if p.due(w / 100, t_s=w * 10.0)[0]]
    # 20 Hz of wall time: a tick 50 ms after the last, at the first step that reaches it
    gaps = [b - a for a, b in zip([0.0, *due], due, strict=False)]
    assert all(0.05 - 1e-9 <= g <= 0.06 + 1e-9 for g in gaps), gaps
    assert 33 <= len(due) <= 40


@given(speed=st.floats(0.5, 200.0), lag=st.floats(0.0, 0.9))
def test_the_pace_is_what_the_simulation_really_kept(speed, lag):
    """Mission time that runs at `speed * (1 - lag)` is told as that pace, not the nominal."""
    p = TickPacer(wall_s=0.0, t_s=0.0)
    kept = speed * (1.0 - lag)
    paces = [p.due(w / 100, t_s=kept * w / 100)[1] for w in range(1, 300)]
    told = [x for x in paces if x is not None]
    assert told and all(x == pytest.approx(kept, rel=1e-6) for x in told)
    assert paces[:4] == [None] * 4  # before a tenth of a second there is nothing to measure
