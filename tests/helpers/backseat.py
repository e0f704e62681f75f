"""A small backseat for tests: follows the frontseat's clock, records what it says, and sends
setpoints and commands in mission time. While it holds a setpoint it answers every navigation
fix, as a real control loop does (and as the frontseat's lockstep waits for)."""

from __future__ import annotations

import asyncio
import json
import math
import subprocess
from collections.abc import Callable
from contextlib import AsyncExitStack
from pathlib import Path

from runtime.bus import Bus
from runtime.clock import FollowerClock
from schemas.frontseat import FrontseatCommand, FrontseatEvent, FrontseatStatus, Mode
from schemas.nav import NavState, Setpoint
from schemas.scenario import Scenario
from schemas.topics import (
    CLOCK,
    FRONTSEAT_COMMAND,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    NAV,
    SETPOINT,
)
from tests.conftest import Processes, start_service


def start_frontseat(procs: Processes, endpoint: str, scenario: Scenario, speed: float,
                    timeline: Path | None = None,
                    wait_for: tuple[str, ...] = ()) -> subprocess.Popen:
    """The frontseat as a service; it dives at once, or once the `wait_for` services are up
    (until then its clock ticks, paused, so that they can start)."""
    params = {"scenario": scenario.model_dump(mode="json"), "speed": speed,
              "timeline": str(timeline) if timeline else None, "wait_for": list(wait_for)}
    return start_service(procs, endpoint, "frontseat", "--params", json.dumps(params),
                         name="frontseat")


class TestBackseat:
    """Subscribes as soon as it is made: make it before the frontseat starts, and it hears
    everything the frontseat says."""

    __test__ = False  # not a pytest class

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.clock = FollowerClock()
        self.events: list[FrontseatEvent] = []
        self.nav: list[NavState] = []
        self.status: FrontseatStatus | None = None
        self._event_seen = asyncio.Event()
        self._nav_seen = asyncio.Event()
        self._answer: Callable[[NavState], None] | None = None
        self._setpoints = bus.publisher(SETPOINT)
        self._commands = bus.publisher(FRONTSEAT_COMMAND)
        self._ticks = bus.subscribe(CLOCK)
        self._feeds = [(bus.subscribe(FRONTSEAT_EVENT), self._on_event),
                       (bus.subscribe(NAV), self._on_nav),
                       (bus.subscribe(FRONTSEAT_STATUS), self._on_status)]
        self._stack = AsyncExitStack()

    async def __aenter__(self) -> TestBackseat:
        self._tg = await self._stack.enter_async_context(asyncio.TaskGroup())
        self._tasks = [self._tg.create_task(self.clock.follow(aiter(self._ticks))),
                       *(self._tg.create_task(sub.feed(on)) for sub, on in self._feeds)]
        return self

    async def __aexit__(self, *exc) -> None:
        for t in self._tasks:
            t.cancel()
        await self._stack.aclose()

    def _on_event(self, ev: FrontseatEvent) -> None:
        self.events.append(ev)
        self._event_seen.set()

    def _on_nav(self, nav: NavState) -> None:
        self.nav.append(nav)
        self._nav_seen.set()
        if self._answer is not None:
            self._answer(nav)

    def _on_status(self, st: FrontseatStatus) -> None:
        self.status = st

    async def wait_event(self, kind: str, timeout_s: float = 60.0) -> FrontseatEvent:
        async def seen() -> FrontseatEvent:
            while True:
                for ev in self.events:
                    if ev.kind == kind:
                        return ev
                self._event_seen.clear()
                await self._event_seen.wait()

        return await asyncio.wait_for(seen(), timeout_s)

    async def wait_mode(self, mode: Mode, timeout_s: float = 60.0) -> FrontseatEvent:
        async def seen() -> FrontseatEvent:
            while True:
                for ev in self.events:
                    if ev.mode is mode and ev.previous_mode is not None:
                        return ev
                self._event_seen.clear()
                await self._event_seen.wait()

        return await asyncio.wait_for(seen(), timeout_s)

    def setpoint(self, heading_deg: float, depth_m: float, surge_mps: float) -> None:
        """One setpoint, answering the newest navigation heard."""
        answers = self.nav[-1].t_s if self.nav else None
        self._setpoints.put(Setpoint(t_s=self.clock.now(), heading_rad=math.radians(heading_deg),
                                     depth_m=depth_m, surge_mps=surge_mps, source="test",
                                     nav_t_s=answers))

    async def hold(self, heading_deg: float, depth_m: float, surge_mps: float,
                   for_s: float) -> None:
        """Answer every navigation fix with the same setpoint for `for_s` mission seconds."""
        await self.answer(lambda _nav: self.setpoint(heading_deg, depth_m, surge_mps), for_s)

    async def answer(self, send: Callable[[NavState], None], for_s: float) -> None:
        """Call `send` with every navigation fix (and the newest now) for `for_s` mission
        seconds: the backseat's control loop."""
        if self.nav:
            send(self.nav[-1])
        self._answer = send
        try:
            end = (self.nav[-1].t_s if self.nav else self.clock.now()) + for_s
            while not self.nav or self.nav[-1].t_s < end:
                self._nav_seen.clear()
                await self._nav_seen.wait()
        finally:
            self._answer = None

    def command(self, kind: str, reason: str = "test") -> None:
        self._commands.put(FrontseatCommand(t_s=self.clock.now(), kind=kind, reason=reason))
