"""Lockstep decisions: when a step waits for the backseat, and when it stops waiting."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from schemas.frontseat import BACKSEAT_STEERS, Mode
from schemas.nav import Setpoint
from sim_frontseat.lockstep import Lockstep


def answer(nav_t: float | None) -> Setpoint:
    return Setpoint(t_s=nav_t or 0.0, heading_rad=0.0, depth_m=5.0, surge_mps=1.5,
                    nav_t_s=nav_t)


@given(mode=st.sampled_from(list(Mode)), nav_t=st.floats(0, 1e4), lag=st.floats(0, 5),
       window=st.floats(0, 1))
def test_a_step_waits_only_for_a_backseat_due_to_answer_and_behind(mode, nav_t, lag, window):
    lock = Lockstep(window_s=window)
    lock.on_setpoint(answer(max(nav_t - lag, 0.0)))
    behind = max(nav_t - lag, 0.0) < nav_t - window - 1e-9
    assert lock.must_wait(mode, nav_t) == (mode in BACKSEAT_STEERS and behind)


def test_setpoints_without_the_navigation_they_answer_do_not_count():
    lock = Lockstep()
    lock.on_setpoint(answer(None))
    assert lock.must_wait(Mode.BACKSEAT, 10.0)


def test_an_older_answer_does_not_pull_the_newest_back():
    lock = Lockstep(window_s=0.0)
    lock.on_setpoint(answer(12.0))
    lock.on_setpoint(answer(11.0))  # overtaken on the way
    assert not lock.must_wait(Mode.BACKSEAT, 12.0)


def test_a_lapsed_backseat_is_not_waited_for_until_it_answers_again():
    lock = Lockstep(window_s=0.3)
    assert lock.must_wait(Mode.BACKSEAT, 100.0)
    lock.waited(0.25, answered=False)
    assert (lock.waits, lock.lapses, lock.wait_s) == (1, 1, 0.25)
    # Stopped: time goes on, step after step, without waiting again...
    assert not any(lock.must_wait(Mode.BACKSEAT, 100.0 + 0.1 * k) for k in range(1, 40))
    # ...until it answers recent navigation: then it is waited for again.
    lock.on_setpoint(answer(104.0))
    assert not lock.must_wait(Mode.BACKSEAT, 104.1)
    assert lock.must_wait(Mode.BACKSEAT, 104.5)
    lock.waited(0.01, answered=True)
    assert (lock.waits, lock.lapses) == (2, 1)


def test_an_answer_that_trails_by_the_window_lets_the_step_go():
    lock = Lockstep(window_s=0.3)
    lock.on_setpoint(answer(99.7))
    assert not lock.must_wait(Mode.HANDOVER, 100.0)
    assert lock.must_wait(Mode.HANDOVER, 100.1)


def test_a_lapse_ends_when_control_is_lost():
    lock = Lockstep()
    assert lock.must_wait(Mode.BACKSEAT, 50.0)
    lock.waited(0.25, answered=False)
    assert lock.lapsed
    assert not lock.must_wait(Mode.LOITER, 53.0)
    assert not lock.lapsed  # nothing to wait for: the frontseat flies, at full speed again
    assert lock.must_wait(Mode.BACKSEAT, 60.0)  # control back: waited for again
