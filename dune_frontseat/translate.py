"""DUNE's navigation and our setpoints, each in the other's terms (pure: no IMC, no bus).

DUNE says where the vehicle is as a geodetic reference point plus a north/east/down offset
from it (EstimatedState); the scenario's local frame hangs from its `origin`, or, without one,
from DUNE's start taken as the scenario's `start`. Our follower says where to go as a heading,
depth and speed (Setpoint); DUNE's FollowReference wants a point to go to, so each setpoint
becomes the point `lookahead_m` ahead of the vehicle along its heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from schemas.geodesy import LocalFrame
from schemas.nav import NavState, Setpoint
from schemas.scenario import Scenario


@dataclass(frozen=True)
class Fix:
    """The fields of one EstimatedState that navigation needs (IMC units: rad, m, m/s)."""

    lat_rad: float
    lon_rad: float
    x_m: float  # north of the reference point
    y_m: float  # east of it
    depth_m: float
    psi_rad: float  # heading, clockwise from north
    u_mps: float  # surge
    vz_mps: float  # down
    r_rps: float  # yaw rate

    def position(self) -> tuple[float, float]:
        """(lat_rad, lon_rad) of the vehicle itself."""
        return LocalFrame(self.lat_rad, self.lon_rad).to_geodetic(self.x_m, self.y_m)


def local_frame(scenario: Scenario, first: Fix) -> LocalFrame:
    """The scenario's frame: at its origin, or placed so that DUNE's first fix is its start."""
    if scenario.origin is not None:
        return LocalFrame.from_degrees(*scenario.origin)
    start = first.position()
    target = scenario.start
    frame = LocalFrame(*start)
    # The origin lies -start from the start, on the origin's own plane (not the start's: they
    # differ by a decimetre a kilometre out): a few corrections on the origin's plane.
    err = (-target[0], -target[1])
    for _ in range(4):
        frame = LocalFrame(*frame.to_geodetic(*err))
        n, e = frame.to_local(*start)
        err = (n - target[0], e - target[1])
    return frame


def nav_state(fix: Fix, t_s: float, frame: LocalFrame, altitude_m: float | None) -> NavState:
    north, east = frame.to_local(*fix.position())
    heading = fix.psi_rad % (2 * math.pi)
    if heading >= 2 * math.pi:  # a hair below zero rounds up to 2 pi
        heading = 0.0
    return NavState(t_s=t_s, north_m=north, east_m=east, depth_m=fix.depth_m,
                    altitude_m=altitude_m, heading_rad=heading,
                    surge_mps=fix.u_mps, depth_rate_mps=fix.vz_mps, yaw_rate_rps=fix.r_rps)


@dataclass(frozen=True)
class ReferencePoint:
    lat_rad: float
    lon_rad: float
    depth_m: float
    speed_mps: float


def reference(nav: NavState, sp: Setpoint, frame: LocalFrame,
              lookahead_m: float) -> ReferencePoint:
    """The point a setpoint steers to: `lookahead_m` ahead of the vehicle on its heading."""
    north = nav.north_m + lookahead_m * math.cos(sp.heading_rad)
    east = nav.east_m + lookahead_m * math.sin(sp.heading_rad)
    lat, lon = frame.to_geodetic(north, east)
    return ReferencePoint(lat, lon, sp.depth_m, sp.surge_mps)


@dataclass
class FixClock:
    """The mission time of each of DUNE's fixes, from DUNE's own stamp on it: its offset from
    our clock is taken at the first fix, so that fixes read late (a busy bridge, TCP handing
    over a second's worth at once) keep the times the vehicle had them at."""

    offset_s: float | None = None

    def mission_t(self, stamp_s: float, now_s: float) -> float:
        if stamp_s <= 0:  # not stamped: when it came is all there is
            return now_s
        if self.offset_s is None:
            self.offset_s = now_s - stamp_s
        return stamp_s + self.offset_s
