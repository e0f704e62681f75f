"""The monitor as a service: it joins read-only, keeps what it hears, and shows it.

Everything it shows is kept by the publishers (retained topics) or sent periodically
(health), so a monitor that attaches late sees the current state at once. Live, it redraws
the terminal in place; `once` prints one snapshot (text or JSON) and ends.
"""

from __future__ import annotations

import asyncio
import shutil
import sys

from pydantic import Field

from runtime.service import Service
from schemas.base import Model
from schemas.topics import (
    DETECTION,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    HEALTH,
    LOG,
    MISSION_STATUS,
    NAV,
)
from services.monitor.render import render
from services.monitor.state import MonitorState

HOME_AND_CLEAR = "\x1b[H\x1b[2J"


class MonitorParams(Model):
    endpoint: str = Field("", description="shown in the header")
    once: bool = Field(False, description="print one snapshot and stop")
    json_out: bool = Field(False, description="the snapshot as JSON (with once)")
    refresh_s: float = Field(0.5, gt=0, description="wall s between redraws")
    gather_s: float = Field(2.5, gt=0, description="once: wall s to listen before printing")
    log_lines: int = Field(12, ge=0, le=200)


class Monitor(Service):
    name = "monitor"
    Params = MonitorParams
    observer = True
    reads = (FRONTSEAT_STATUS, FRONTSEAT_EVENT, NAV, MISSION_STATUS, DETECTION, HEALTH, LOG)

    async def run(self) -> None:
        p = self.params
        self.state = MonitorState(self.ctx.vehicle, p.endpoint, p.log_lines)
        st = self.state
        feeds = [
            (self.ctx.subscribe(FRONTSEAT_STATUS), lambda m: setattr(st, "status", m)),
            (self.ctx.subscribe(FRONTSEAT_EVENT), st.on_event),
            (self.ctx.subscribe(NAV), lambda m: setattr(st, "nav", m)),
            (self.ctx.subscribe(MISSION_STATUS), lambda m: setattr(st, "mission", m)),
            (self.ctx.subscribe(DETECTION), lambda m: setattr(st, "detection", m)),
            (self.ctx.subscribe(HEALTH), st.on_health),
            (self.ctx.subscribe(LOG), st.on_log),
        ]
        async with asyncio.TaskGroup() as tg:
            tasks = [tg.create_task(self._feed(sub, handle)) for sub, handle in feeds]
            tasks.append(tg.create_task(self._presence()))
            try:
                await (self._once() if p.once else self._live())
            finally:
                for t in tasks:
                    t.cancel()

    @staticmethod
    async def _feed(sub, handle) -> None:
        async for msg in sub:
            handle(msg)

    async def _presence(self) -> None:
        async for change in self.ctx.bus.watch_presence():
            self.state.on_presence(change.service, change.alive)

    async def _once(self) -> None:
        # Listen long enough for the retained state and two health records of each service
        # (rates need two), then print.
        await asyncio.sleep(self.params.gather_s)
        snap = self.state.snapshot()
        text = snap.model_dump_json(indent=1) if self.params.json_out else render(snap, 120)
        sys.stdout.write(text + "\n")
        sys.stdout.flush()

    async def _live(self) -> None:
        tty = sys.stdout.isatty()
        while True:
            width = shutil.get_terminal_size((120, 40)).columns
            screen = render(self.state.snapshot(), width=width)
            sys.stdout.write((HOME_AND_CLEAR if tty else "\n") + screen + "\n")
            sys.stdout.flush()
            await asyncio.sleep(self.params.refresh_s)
