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

from runtime.bus import PresenceWatch
from runtime.service import Latest, Service
from runtime.tasks import run_with_daemons
from schemas.base import Model
from schemas.monitor import MonitorSnapshot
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
        # What the snapshot shows only the newest of is read when it is drawn.
        self.latest: dict[str, Latest] = {
            "status": self.ctx.latest(FRONTSEAT_STATUS),
            "nav": self.ctx.latest(NAV),
            "mission": self.ctx.latest(MISSION_STATUS),
            "detection": self.ctx.latest(DETECTION),
        }
        feeds = [
            self.ctx.subscribe(FRONTSEAT_EVENT).feed(st.on_event),
            self.ctx.subscribe(HEALTH).feed(st.on_health),
            self.ctx.subscribe(LOG).feed(st.on_log),
        ]
        presence = self.ctx.bus.watch_presence()
        self.ctx.ready()
        await run_with_daemons(self._once() if p.once else self._live(), *feeds,
                               self._presence(presence))

    async def _presence(self, presence: PresenceWatch) -> None:
        async for change in presence:
            self.state.on_presence(change.service, change.alive)

    def _snapshot(self) -> MonitorSnapshot:
        for attr, latest in self.latest.items():
            setattr(self.state, attr, latest.value)
        return self.state.snapshot()

    async def _once(self) -> None:
        # Listen long enough for the retained state and two health records of each service
        # (rates need two), then print.
        await asyncio.sleep(self.params.gather_s)
        snap = self._snapshot()
        text = snap.model_dump_json(indent=1) if self.params.json_out else render(snap, 120)
        sys.stdout.write(text + "\n")
        sys.stdout.flush()

    async def _live(self) -> None:
        tty = sys.stdout.isatty()
        while True:
            width = shutil.get_terminal_size((120, 40)).columns
            screen = render(self._snapshot(), width=width)
            sys.stdout.write((HOME_AND_CLEAR if tty else "\n") + screen + "\n")
            sys.stdout.flush()
            await asyncio.sleep(self.params.refresh_s)
