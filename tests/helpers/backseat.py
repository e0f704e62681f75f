"""A small backseat for tests: follows the frontseat's clock, records what it says, and sends
setpoints and commands in mission time."""

from __future__ import annotations

import asyncio
import json
import math
import subprocess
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
                    timeline: Path | None = None) -> subprocess.Popen:
    params = {"scenario": scenario.model_dump(mode="json"), "speed": speed,
              "timeline": str(timeline) if timeline else None}
    return start_service(procs, endpoint, "frontseat", "--params", json.dumps(params),
                         name="frontseat")


class TestBackseat:
    __test__ = False  # not a pytest class

    def __init__(self, bus: Bus) -> None:
        self.bus = bus
        self.clock = FollowerClock()
        self.events: list[FrontseatEvent] = []
        self.nav: list[NavState] = []
        self.status: FrontseatStatus | None = None
        self._event_seen = asyncio.Event()
        self._setpoints = bus.publisher(SETPOINT)
        self._commands = bus.publisher(FRONTSEAT_COMMAND)
        self._stack = AsyncExitStack()

    async def __aenter__(self) -> TestBackseat:
        self._tg = await self._stack.enter_async_context(asyncio.TaskGroup())
        self._tasks = [
            self._tg.create_task(self.clock.follow(aiter(self.bus.subscribe(CLOCK)))),
            self._tg.create_task(self._record_events()),
            self._tg.create_task(self._record_nav()),
            self._tg.create_task(self._record_status()),
        ]
        return self

    async def __aexit__(self, *exc) -> None:
        for t in self._tasks:
            t.cancel()
        await self._stack.aclose()

    async def _record_events(self) -> None:
        async for ev in self.bus.subscribe(FRONTSEAT_EVENT):
            self.events.append(ev)
            self._event_seen.set()

    async def _record_nav(self) -> None:
        async for nav in self.bus.subscribe(NAV):
            self.nav.append(nav)

    async def _record_status(self) -> None:
        async for st in self.bus.subscribe(FRONTSEAT_STATUS):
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
        self._setpoints.put(Setpoint(t_s=self.clock.now(), heading_rad=math.radians(heading_deg),
                                     depth_m=depth_m, surge_mps=surge_mps, source="test"))

    async def hold(self, heading_deg: float, depth_m: float, surge_mps: float,
                   for_s: float, rate_hz: float = 2.0) -> None:
        """Send the same setpoint at `rate_hz` for `for_s` mission seconds."""
        end = self.clock.now() + for_s
        async for _ in self.clock.every(1.0 / rate_hz):
            if self.clock.now() >= end:
                return
            self.setpoint(heading_deg, depth_m, surge_mps)

    def command(self, kind: str, reason: str = "test") -> None:
        self._commands.put(FrontseatCommand(t_s=self.clock.now(), kind=kind, reason=reason))
