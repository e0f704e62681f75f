"""The vehicle's own record of its flight: the trajectory at 1 Hz mission time, the navigation
(where the vehicle believed it was) at the same times, the extremes flown (vertical speed,
altitude, depth) over every navigation step, and the timeline of its modes. The trajectory is
the truth where the frontseat knows it (our simulator), else its own estimate (DUNE), and the
navigation file says which. It is the frontseat's, not what was heard on the bus, so the
mission report's track and limits come from here; written at every event and every few seconds
while flying, so a frontseat that dies leaves it too."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Literal

from runtime.files import write_atomically
from schemas.nav import NavState
from schemas.report import FlownLimits, NavigationRecord
from schemas.timeline import TimelineEntry

RECORD_EVERY_WALL_S = 2.0  # the record on disk is at most this old if the process dies


class FlightRecord:
    def __init__(self, trajectory_source: Literal["truth", "estimate"] = "truth") -> None:
        """`trajectory_source`: what `add` is given as the trajectory's fixes."""
        self.trajectory_source = trajectory_source
        self.rows: list[list[float | None]] = []
        self.navigation_rows: list[tuple[float, float, float]] = []
        self.max_vertical_speed = 0.0
        self.min_altitude: float | None = None
        self.max_depth = 0.0

    def add(self, nav: NavState, row: bool, estimate: NavState | None = None) -> None:
        """One navigation step, `nav` of the trajectory's source, `estimate` the vehicle's own
        (None: the same); `row`: also a trajectory row. The extremes are the trajectory's."""
        self.max_vertical_speed = max(self.max_vertical_speed, abs(nav.depth_rate_mps))
        if nav.altitude_m is not None:
            self.min_altitude = (nav.altitude_m if self.min_altitude is None
                                 else min(self.min_altitude, nav.altitude_m))
        self.max_depth = max(self.max_depth, nav.depth_m)
        if row:
            self.rows.append([round(nav.t_s, 2), round(nav.north_m, 2), round(nav.east_m, 2),
                              round(nav.depth_m, 2), None if nav.altitude_m is None
                              else round(nav.altitude_m, 2),
                              round(math.degrees(nav.heading_rad) % 360.0, 1)])
            est = estimate or nav
            self.navigation_rows.append((round(est.t_s, 2), round(est.north_m, 2),
                                         round(est.east_m, 2)))

    def limits(self) -> FlownLimits:
        return FlownLimits(
            max_vertical_speed=round(self.max_vertical_speed, 4),
            min_altitude=None if self.min_altitude is None else round(self.min_altitude, 3),
            max_depth=round(self.max_depth, 3))

    def navigation(self) -> NavigationRecord:
        return NavigationRecord(trajectory_source=self.trajectory_source,
                                rows=self.navigation_rows)

    def write(self, trajectory: str | Path | None, flown: str | Path | None,
              navigation: str | Path | None = None) -> None:
        if trajectory:
            write_atomically(trajectory, json.dumps(self.rows) + "\n")
        if flown:
            write_atomically(flown, self.limits().model_dump_json() + "\n")
        if navigation:
            write_atomically(navigation, self.navigation().model_dump_json() + "\n")


def write_timeline(path: str | Path, timeline: list[TimelineEntry]) -> None:
    """The timeline file (design 4.4): one entry per change of mode, the first DIVE at 0."""
    rows = [e.model_dump(mode="json") for e in timeline]
    write_atomically(path, json.dumps(rows, indent=1) + "\n")
