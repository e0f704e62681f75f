"""The back-off for a service a query found not there (absence.py), on its own."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.mission_handler.absence import Absent, still_absent


def test_the_waits_double_from_half_a_second_up_to_eight():
    absent, t, waits = None, 100.0, []
    for _ in range(8):
        absent, _waited, wait = still_absent(absent, t, limit_s=1000.0)
        assert wait is not None
        waits.append(wait)
        t += wait
    assert waits == [0.5, 1.0, 2.0, 4.0, 8.0, 8.0, 8.0, 8.0]


def test_the_first_absence_starts_the_clock_and_asks_again_after_the_first_wait():
    absent, waited, wait = still_absent(None, 42.0, limit_s=10.0)
    assert absent.since_t_s == 42.0 and waited == 0.0
    assert absent.retry_t_s == 42.0 + wait
    assert absent.waiting(42.0 + wait / 2)
    assert not absent.waiting(42.0 + wait)  # due at the retry time itself


def test_the_first_ask_after_the_limit_gives_none_and_says_how_long_it_lasted():
    absent, _, _ = still_absent(None, 10.0, limit_s=5.0)
    absent, waited, wait = still_absent(absent, 14.9, limit_s=5.0)
    assert wait is not None and waited == pytest.approx(4.9)
    absent, waited, wait = still_absent(absent, 15.0, limit_s=5.0)
    assert wait is None and waited == pytest.approx(5.0)
    assert absent.since_t_s == 10.0


def test_a_zero_limit_gives_up_at_once():
    absent, waited, wait = still_absent(None, 3.0, limit_s=0.0)
    assert wait is None and waited == 0.0 and absent.since_t_s == 3.0


def test_an_absence_given_back_is_the_same_one():
    first = Absent(since_t_s=1.0, retry_t_s=1.0)
    again, _, _ = still_absent(first, 2.0, limit_s=60.0)
    assert again is first


@settings(max_examples=30)
@given(t0=st.floats(0.0, 1e5), limit=st.floats(0.0, 100.0),
       gaps=st.lists(st.floats(0.0, 20.0), min_size=1, max_size=25))
def test_asked_at_any_times_since_stays_and_the_waits_only_grow(t0, limit, gaps):
    """However the asks are spaced (even during a back-off), the absence dates from the
    first, each wait is double the one before up to the most, and None comes exactly once
    the limit has passed."""
    absent, t, waits = None, t0, []
    for gap in [0.0, *gaps]:
        t += gap
        absent, waited, wait = still_absent(absent, t, limit)
        assert absent.since_t_s == t0
        assert waited == pytest.approx(t - t0)
        if t - t0 >= limit:
            assert wait is None
            continue
        assert wait is not None
        assert absent.retry_t_s == pytest.approx(t + wait)
        assert not absent.waiting(t + wait) and absent.waiting(t + wait * 0.99)
        waits.append(wait)
    if waits:
        assert waits[0] == 0.5
    for a, b in itertools.pairwise(waits):
        assert b == min(2 * a, 8.0)
    assert all(0.5 <= w <= 8.0 for w in waits)
