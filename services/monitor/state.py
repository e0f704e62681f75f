"""Everything the monitor has heard, kept as the latest of each kind, and its snapshot.

Pure: it is fed messages and asked for a snapshot. Message rates come from consecutive health
records of each service (messages counted over its uptime), not from our own sampling.
"""

from __future__ import annotations

import bisect
import math
from datetime import UTC, datetime

from schemas.detection import DetectionReport
from schemas.frontseat import FrontseatEvent, FrontseatStatus
from schemas.health import Health
from schemas.log import LogRecord
from schemas.mission import MissionStatus
from schemas.monitor import (
    EventView,
    GapView,
    LogView,
    MissionView,
    MonitorSnapshot,
    NavView,
    ServiceView,
    TargetView,
)
from schemas.nav import NavState


def _keep_newest(items: list, item, n: int, key) -> None:
    """Insert `item` in order of `key`, then keep only the newest `n`."""
    bisect.insort(items, item, key=key)
    del items[:max(0, len(items) - n)]


class MonitorState:
    def __init__(self, vehicle: str, endpoint: str, log_lines: int = 12,
                 event_lines: int = 6) -> None:
        self.vehicle = vehicle
        self.endpoint = endpoint
        self.status: FrontseatStatus | None = None
        self.nav: NavState | None = None
        self.mission: MissionStatus | None = None
        self.detection: DetectionReport | None = None
        self.health: dict[str, Health] = {}
        self.rates: dict[str, dict[str, float]] = {}
        self.alive: dict[str, bool] = {}
        self.logs: list[LogRecord] = []  # the newest `log_lines`, oldest first
        self._log_lines = log_lines
        self.events: list[FrontseatEvent] = []  # the newest `event_lines`, oldest first
        self._event_lines = event_lines

    def on_event(self, event: FrontseatEvent) -> None:
        _keep_newest(self.events, event, self._event_lines, key=lambda e: e.t_s)

    def on_log(self, record: LogRecord) -> None:
        # A late monitor gets each service's cached records in a burst, service by service:
        # keep the newest by time, not the last to arrive.
        _keep_newest(self.logs, record, self._log_lines, key=lambda r: r.wall)

    def on_health(self, h: Health) -> None:
        before = self.health.get(h.service)
        if before is not None and h.uptime_s > before.uptime_s:
            dt = h.uptime_s - before.uptime_s
            old = {(c.key, c.direction): c.messages for c in before.topics}
            self.rates[h.service] = {
                f"{c.direction} {c.key}": round((c.messages - old.get((c.key, c.direction), 0))
                                                / dt, 1)
                for c in h.topics}
        self.health[h.service] = h

    def on_presence(self, service: str, alive: bool) -> None:
        self.alive[service] = alive

    def snapshot(self) -> MonitorSnapshot:
        st, nav, ms, det = self.status, self.nav, self.mission, self.detection
        names = sorted(set(self.health) | set(self.alive))
        services = []
        for name in names:
            h = self.health.get(name)
            services.append(ServiceView(
                name=name, alive=self.alive.get(name, False),
                state=h.state if h else None, pid=h.pid if h else None,
                uptime_s=round(h.uptime_s, 1) if h else None,
                rates_hz=self.rates.get(name, {}),
                rejected={c.key: sum(c.rejected.values()) for c in h.topics
                          if c.rejected} if h else {},
                detail=h.detail if h else ""))
        return MonitorSnapshot(
            vehicle=self.vehicle, endpoint=self.endpoint,
            wall=datetime.now(UTC).isoformat(timespec="seconds"),
            mode=st.mode if st else None, mode_since_s=st.mode_since_s if st else None,
            t_s=(nav.t_s if nav else st.t_s if st else None),
            real_time_factor=st.real_time_factor if st else None,
            lockstep_waits=st.lockstep_waits if st else 0,
            lockstep_wait_s=st.lockstep_wait_s if st else 0.0,
            lockstep_lapses=st.lockstep_lapses if st else 0,
            computing=st.computing if st else False,
            nav=NavView(t_s=nav.t_s, north_m=round(nav.north_m, 2), east_m=round(nav.east_m, 2),
                        depth_m=round(nav.depth_m, 2),
                        altitude_m=None if nav.altitude_m is None else round(nav.altitude_m, 2),
                        heading_deg=round(math.degrees(nav.heading_rad) % 360.0, 1) % 360.0,
                        surge_mps=round(nav.surge_mps, 2)) if nav else None,
            mission=MissionView(phase=ms.phase, subareas_done=ms.subareas_done,
                                subareas_total=ms.subareas_total,
                                subareas_skipped=ms.subareas_skipped, current=ms.current,
                                planning=ms.planning, detail=ms.detail) if ms else None,
            targets=[TargetView(id=t.id, center_m=t.center_m, size_m=t.size_m,
                                yaw_deg=round(math.degrees(t.yaw_rad) % 180.0, 1),
                                top_depth_m=t.top_depth_m)
                     for t in (det.targets if det else [])],
            gaps=[GapView(id=g.id, area_m2=g.area_m2, cells=g.cells)
                  for g in (det.gaps if det else [])],
            services=services,
            events=[EventView(t_s=e.t_s, kind=e.kind, mode=e.mode, reason=e.reason)
                    for e in self.events],
            logs=[LogView(service=r.service, level=r.level, event=r.event, t_s=r.t_s,
                          wall=r.wall, fields=r.fields)
                  for r in self.logs],
        )
