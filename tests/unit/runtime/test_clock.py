"""Mission clocks with a hand-driven monotonic clock: no sleeping, no timing."""

from __future__ import annotations

import asyncio
import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.clock import MAX_EXTRAPOLATION_WALL_S, Clock, FollowerClock, MasterClock


class FakeTime:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@settings(max_examples=50)
@given(
    speed=st.floats(0.5, 200),
    delays=st.lists(st.floats(0, 0.02), min_size=5, max_size=60),
)
def test_follower_tracks_the_master_within_the_smallest_delay(speed, delays):
    mono = FakeTime()
    master = MasterClock(speed, monotonic=mono)
    follower = FollowerClock(monotonic=mono)
    previous = -1.0
    for delay in delays:
        tick = master.tick()
        mono.t += delay  # in flight
        follower.observe(tick)
        truth = master.now()
        est = follower.now()
        assert est <= truth + 1e-9
        assert truth - est <= delay * speed + 1e-6
        assert est >= previous
        previous = est
        mono.t += 0.05 - delay
    # between ticks it runs on at the master's speed
    a = follower.now()
    mono.t += 0.1
    assert follower.now() - a == pytest.approx(0.1 * speed, rel=1e-6)


def test_follower_time_stops_without_ticks_and_resumes():
    mono = FakeTime()
    master = MasterClock(10.0, monotonic=mono)
    follower = FollowerClock(monotonic=mono)
    follower.observe(master.tick())
    mono.t += 10.0
    frozen = follower.now()
    assert frozen == pytest.approx(MAX_EXTRAPOLATION_WALL_S * 10.0)
    assert follower.stale
    mono.t += 5.0
    assert follower.now() == frozen
    follower.observe(master.tick())
    assert not follower.stale
    assert follower.now() == pytest.approx(master.now())


def test_follower_restarts_with_a_restarted_master():
    mono = FakeTime()
    follower = FollowerClock(monotonic=mono)
    first = MasterClock(5.0, monotonic=mono)
    for _ in range(10):
        follower.observe(first.tick())
        mono.t += 1.0
    assert follower.now() > 40
    second = MasterClock(5.0, monotonic=mono)  # seq and time start over
    follower.observe(second.tick())
    assert follower.now() == pytest.approx(0.0, abs=1e-6)
    assert follower.resets == 1


class SteppedClock(Clock):
    """Mission time that moves only when it is slept through or worked through: `every` on
    it runs the same whatever the host is doing."""

    def __init__(self) -> None:
        self.t = 0.0

    @property
    def speed(self) -> float:
        return 1.0

    def now(self) -> float:
        return self.t

    async def sleep_until(self, t_s: float) -> None:
        await asyncio.sleep(0)
        self.t = max(self.t, t_s)


@settings(max_examples=60, deadline=None)
@given(period=st.floats(0.5, 20.0),
       works=st.lists(st.floats(0.0, 100.0) | st.just(0.0), min_size=2, max_size=30))
def test_every_keeps_its_schedule_and_skips_overruns(period, works):
    """Deadlines stay on the grid whatever the body costs; a body that overruns by a period
    or more skips the ticks it covered (counted), never fires them in a burst, and the next
    tick is the last one of the grid not after it ended."""
    clock = SteppedClock()

    async def run() -> list[tuple[float, float]]:
        out = []  # (due, mission time when its body ended)
        async for due in clock.every(period):
            clock.t += works[len(out)]
            out.append((due, clock.t))
            if len(out) == len(works):
                return out
        return out

    seen = asyncio.run(run())
    skipped = 0
    for (due, ended), (nxt, _) in itertools.pairwise(seen):
        steps = round((nxt - due) / period)
        assert nxt - due == pytest.approx(steps * period, abs=1e-6)  # on the grid
        assert steps >= 1
        if ended - (due + period) >= period:  # overran by whole periods: those are skipped
            assert ended - period < nxt <= ended + 1e-6
        else:
            assert steps == 1
        skipped += steps - 1
    assert clock.missed_ticks == skipped


async def test_every_on_the_real_clock_skips_an_overrun_instead_of_bursting():
    clock = MasterClock(500.0)
    seen = []
    async for due in clock.every(5.0):
        seen.append(due)
        if len(seen) == 3:
            await asyncio.sleep(0.05)  # 25 mission s of work at least: five ticks overrun
        if len(seen) == 6:
            break
    gaps = [b - a for a, b in itertools.pairwise(seen)]
    # A busy host may wake the loop late and skip more; it never fires two ticks in a burst.
    assert all(g >= 5.0 - 1e-9 for g in gaps)
    assert gaps[2] >= 25.0 - 1e-9
    assert clock.missed_ticks == sum(round(g / 5.0) - 1 for g in gaps)
    assert all((d - seen[0]) % 5.0 == pytest.approx(0.0, abs=1e-9) for d in seen)


def test_a_paused_clock_stands_still_then_runs_from_where_it_stood():
    mono = FakeTime()
    master = MasterClock(20.0, monotonic=mono)
    follower = FollowerClock(monotonic=mono)
    for _ in range(30):
        follower.observe(master.tick(0.0, paused=True))
        mono.t += 0.05
        assert follower.now() == 0.0
    master.rebase(0.0)
    follower.observe(master.tick())
    mono.t += 1.0
    assert follower.now() == pytest.approx(20.0, abs=1e-6)
    assert follower.resets == 0


def test_a_master_changes_speed_without_a_jump_in_time():
    mono = FakeTime()
    master = MasterClock(50.0, monotonic=mono)
    mono.t += 2.0
    assert master.now() == pytest.approx(100.0)
    master.set_speed(1.0)
    assert master.now() == pytest.approx(100.0)
    mono.t += 3.0
    assert master.now() == pytest.approx(103.0)
    master.set_speed(50.0, t_s=103.5)  # from the owner's own time
    mono.t += 0.1
    assert master.now() == pytest.approx(108.5)


def test_followers_learn_what_computing_costs_the_mission():
    mono = FakeTime()
    master = MasterClock(50.0, monotonic=mono)
    follower = FollowerClock(monotonic=mono)
    follower.observe(master.tick())
    assert follower.compute_speed == follower.speed == 50.0  # nothing said: as fast
    master.set_compute_speed(1.0)
    follower.observe(master.tick())
    assert (follower.speed, follower.compute_speed) == (50.0, 1.0)
