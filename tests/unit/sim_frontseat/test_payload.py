"""The payload's sonar schedule, fed navigation times as any frontseat would send them."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st

from schemas.scenario import Scenario
from sim_frontseat.payload.payload import SONAR_MIN_DEPTH_M, Payload

SCENARIO = Scenario.model_validate({"multibeam": {"rate": 2.0},
                                    "survey": {"sonar_off": [[30.0, 40.0]]}})


@given(gaps=st.lists(st.floats(0.01, 2.0), min_size=1, max_size=200),
       depth=st.floats(0.0, 20.0))
@example(gaps=[1.9999999999999998, 0.01], depth=5.0)  # a period's start by rounding only
def test_one_ping_a_period_at_most_and_none_while_the_sonar_is_off(gaps, depth):
    payload = Payload(SCENARIO)
    times = np.cumsum(gaps)
    pinged = [t for t in times if payload.due(float(t), depth)]
    assert payload.pings == len(pinged)
    if depth < SONAR_MIN_DEPTH_M:
        assert not pinged
        return
    # Periods are told apart to a nanosecond: a time a rounding error short of a period's
    # start is in that period.
    def slot(t):
        return np.floor(np.asarray(t) / payload.period_s + 1e-9)
    assert np.all(np.diff(slot(pinged)) >= 1)  # never two in one period
    assert not any(30.0 <= t < 40.0 for t in pinged)
    # A fix that opens a new period outside the sonar-off window always gets its ping.
    for prev, t in itertools.pairwise(times):
        fresh = slot(t) > slot(prev)
        if fresh and not 30.0 <= t < 40.0:
            assert t in pinged


def test_on_the_surface_there_is_no_ping():
    payload = Payload(SCENARIO)
    assert not any(payload.due(t, 10.0, running=False) for t in np.arange(0, 10, 0.1))
    assert payload.pings == 0
