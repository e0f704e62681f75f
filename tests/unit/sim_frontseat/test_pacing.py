"""The clock owner's ticks: a wall-time rate, and the pace really kept, from hand-fed times."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim_frontseat.pacing import UNMEASURED_PACE_MAX, TickPacer


def test_ticks_keep_a_wall_rate_whatever_mission_time_does():
    p = TickPacer(wall_s=0.0, t_s=0.0)
    due = [w / 100 for w in range(1, 201) if p.due(w / 100, t_s=w * 10.0, speed=50.0)[0]]
    # 20 Hz of wall time: a tick 50 ms after the last, at the first step that reaches it
    gaps = [b - a for a, b in zip([0.0, *due], due, strict=False)]
    assert all(0.05 - 1e-9 <= g <= 0.06 + 1e-9 for g in gaps), gaps
    assert 33 <= len(due) <= 40


@given(speed=st.floats(0.5, 200.0), lag=st.floats(0.0, 0.9))
def test_the_pace_is_what_the_simulation_really_kept(speed, lag):
    """Mission time that runs at `speed * (1 - lag)` is told as that pace, not the nominal."""
    p = TickPacer(wall_s=0.0, t_s=0.0)
    kept = speed * (1.0 - lag)
    due = [p.due(w / 100, t_s=kept * w / 100, speed=speed) for w in range(1, 300)]
    paces = [pace for tick, pace in due if tick]
    # Before a tenth of a second there is nothing to measure: the limit is told, capped.
    assert paces[0] == min(speed, UNMEASURED_PACE_MAX)
    assert all(x == pytest.approx(kept, rel=1e-6) for x in paces[3:])


@given(speed=st.floats(1.0, 10_000.0))
def test_a_fresh_pace_never_tells_more_than_the_cap(speed):
    """Right after a start or a change of speed, followers are not sent minutes ahead."""
    p = TickPacer(wall_s=5.0, t_s=100.0)
    p.reset(5.0, 100.0)
    tick, pace = p.due(5.06, t_s=100.5, speed=speed)
    assert tick and pace <= UNMEASURED_PACE_MAX
