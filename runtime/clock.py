"""The mission clock: one time for the whole vehicle, possibly faster than real time.

The simulated frontseat owns a MasterClock and publishes it; every other process follows it
with a FollowerClock. Mission logic reads time and sleeps only through a Clock, so a speed
factor runs a whole mission faster with the same behaviour. A WallClock serves against a real
frontseat, or tools that need no simulation.
"""

from __future__ import annotations

import asyncio
import math
import time
from abc import ABC, abstractmethod
from collections.abc import AsyncIterator, Callable

from schemas.clock import ClockTick

# A follower stops its time this long after the last tick: without its owner,
# mission time stands still rather than running on by itself.
MAX_EXTRAPOLATION_WALL_S = 2.0
# Longest sleep between looks at the estimate.
SLEEP_SLICE_WALL_S = 0.25
# A tick this far ahead of the estimate means the master's time jumped.
RESET_THRESHOLD_MISSION_S = 1.0
# `--speed max`: a limit no host reaches, so that only the owner's lockstep holds time back.
SPEED_MAX = 10_000.0


def parse_speed(text: str) -> float:
    """A speed from the command line: a positive factor of real time, or `max`."""
    if text.strip().lower() == "max":
        return SPEED_MAX
    try:
        speed = float(text)
    except ValueError:
        raise ValueError(f"--speed takes a positive number or max, got {text!r}") from None
    if not speed > 0 or not math.isfinite(speed):
        raise ValueError(f"--speed must be positive, got {text}")
    return min(speed, SPEED_MAX)


def speed_text(speed: float) -> str:
    return "max" if speed >= SPEED_MAX else f"{speed:g}"


class Clock(ABC):
    """Mission time in seconds, sleeping and periodic timers in mission time."""

    missed_ticks: int = 0

    @property
    @abstractmethod
    def speed(self) -> float:
        """Mission seconds per wall second."""

    @property
    def compute_speed(self) -> float:
        """Mission seconds per wall second while a service computes: what a plan or a
        detection costs the mission (a simulation may run those at the vehicle's speed)."""
        return self.speed

    @abstractmethod
    def now(self) -> float:
        """Mission time, s."""

    @property
    def ready(self) -> bool:
        return True

    async def wait_ready(self) -> None:
        return None

    @abstractmethod
    async def sleep_until(self, t_s: float) -> None:
        """Return once mission time has reached t_s. Always yields to the event loop, even
        when t_s is past, so a loop that runs behind its schedule cannot starve the others."""

    async def sleep(self, dt_s: float) -> None:
        await self.sleep_until(self.now() + dt_s)

    async def every(self, period_s: float, *, start_s: float | None = None) -> AsyncIterator[float]:
        """Yield the scheduled mission times start, start + period, ...

        Deadlines are absolute, so the rate holds in mission time however long the loop body
        takes; when the body overruns whole periods those ticks are skipped (and counted in
        `missed_ticks`) instead of firing in a burst.
        """
        if period_s <= 0:
            raise ValueError("period_s must be positive")
        await self.wait_ready()
        due = self.now() if start_s is None else start_s
        while True:
            await self.sleep_until(due)
            yield due
            due += period_s
            behind = self.now() - due
            if behind >= period_s:
                skip = math.floor(behind / period_s)
                self.missed_ticks += skip
                due += skip * period_s


class WallClock(Clock):
    """Unix time; mission time is wall time."""

    @property
    def speed(self) -> float:
        return 1.0

    def now(self) -> float:
        return time.time()

    async def sleep_until(self, t_s: float) -> None:
        await asyncio.sleep(max(t_s - time.time(), 0.0))


class MasterClock(Clock):
    """The owner's clock: mission time runs at `speed` from `start_s`, on this host's
    monotonic clock. `publish()` sends it to the followers."""

    def __init__(
        self, speed: float, start_s: float = 0.0, monotonic: Callable[[], float] = time.monotonic
    ) -> None:
        if speed <= 0:
            raise ValueError("speed must be positive")
        self._speed = speed
        self._mono = monotonic
        self._t0 = start_s
        self._m0 = monotonic()
        self._seq = 0
        self._compute_speed: float | None = None

    def set_compute_speed(self, speed: float | None) -> None:
        """Say (in every tick) how fast mission time runs while a service computes."""
        self._compute_speed = speed

    @property
    def speed(self) -> float:
        return self._speed

    def now(self) -> float:
        return self._t0 + (self._mono() - self._m0) * self._speed

    async def sleep_until(self, t_s: float) -> None:
        await asyncio.sleep(max((t_s - self.now()) / self._speed, 0.0))

    @property
    def compute_speed(self) -> float:
        return self._compute_speed or self._speed

    def rebase(self, t_s: float) -> None:
        """Make `t_s` the mission time now: for an owner that fell behind its own pace."""
        self._t0 = t_s
        self._m0 = self._mono()

    def set_speed(self, speed: float, t_s: float | None = None) -> None:
        """Run at `speed` from now on, from mission time `t_s` (default: this clock's)."""
        if speed <= 0:
            raise ValueError("speed must be positive")
        self.rebase(self.now() if t_s is None else t_s)
        self._speed = speed

    def tick(self, t_s: float | None = None, paused: bool = False,
             pace: float | None = None) -> ClockTick:
        """The tick to publish: this clock's time, or the owner's own `t_s`; `pace` is the
        speed the owner really keeps, when it is behind its own."""
        self._seq += 1
        t = self.now() if t_s is None else t_s
        speed = self._speed if pace is None else min(max(pace, 1e-3), self._speed)
        return ClockTick(t_s=max(t, 0.0), speed=speed, seq=self._seq, paused=paused,
                         compute_speed=self._compute_speed)


class FollowerClock(Clock):
    """Mission time from the master's ticks.

    Each tick says the master's time when it was sent and how fast that time runs (the
    master reports the pace it really keeps, which is below its nominal speed when it falls
    behind). Between ticks time runs on at that pace from the newest tick, for at most
    MAX_EXTRAPOLATION_WALL_S. A tick that arrives late would pull the estimate back: time then
    holds still until it is caught up, so it never goes backwards, except when the master
    itself restarted.
    """

    def __init__(self, monotonic: Callable[[], float] = time.monotonic) -> None:
        self._mono = monotonic
        self._speed = 1.0
        self._compute_speed: float | None = None
        self._anchor_t = 0.0  # the newest tick's time...
        self._anchor_mono = -math.inf  # ...and when it arrived
        self._last_seq = -1
        self._last_now = -math.inf
        self._paused = False
        self._ready = asyncio.Event()
        self._changed = asyncio.Event()
        self.resets = 0

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def compute_speed(self) -> float:
        return self._compute_speed or self._speed

    @property
    def ready(self) -> bool:
        return self._ready.is_set()

    async def wait_ready(self) -> None:
        await self._ready.wait()

    @property
    def stale(self) -> bool:
        """No tick for MAX_EXTRAPOLATION_WALL_S: mission time has stopped."""
        return self._mono() - self._anchor_mono > MAX_EXTRAPOLATION_WALL_S

    def observe(self, tick: ClockTick) -> None:
        m = self._mono()
        was_stale = self.ready and self.stale
        restarted = self.ready and (tick.seq < self._last_seq
                                    or tick.t_s - self.now() > RESET_THRESHOLD_MISSION_S)
        if restarted and not self._paused:
            self.resets += 1
        if restarted or tick.paused or self._paused:
            self._last_now = -math.inf  # the master's word goes, even backwards
        self._paused = tick.paused
        self._speed = tick.speed
        self._compute_speed = tick.compute_speed
        self._anchor_t, self._anchor_mono, self._last_seq = tick.t_s, m, tick.seq
        self._ready.set()
        if was_stale:
            self._changed.set()
            self._changed = asyncio.Event()

    def now(self) -> float:
        if not self.ready:
            return 0.0
        if self._paused:
            return self._anchor_t
        m = min(self._mono(), self._anchor_mono + MAX_EXTRAPOLATION_WALL_S)
        t = max(self._anchor_t + (m - self._anchor_mono) * self._speed, self._last_now)
        self._last_now = t
        return t

    async def sleep_until(self, t_s: float) -> None:
        await self.wait_ready()
        await asyncio.sleep(0)
        while True:
            remaining = t_s - self.now()
            if remaining <= 0:
                return
            if self.stale:
                await self._changed.wait()  # time stands still until the master is back
                continue
            if self._paused:
                await asyncio.sleep(SLEEP_SLICE_WALL_S)  # until the mission starts
                continue
            # In slices, so that a restarted or re-timed master is noticed soon.
            await asyncio.sleep(min(remaining / self._speed, SLEEP_SLICE_WALL_S))

    async def follow(self, ticks: AsyncIterator[ClockTick]) -> None:
        """Feed the clock from a stream of ticks, until the stream ends or is cancelled."""
        async for tick in ticks:
            self.observe(tick)
