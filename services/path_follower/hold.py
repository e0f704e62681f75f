"""The follower's own hold, for when it has control and nothing to fly: a circle of its own.

A healthy backseat never falls silent: when the queue runs dry, the follower circles where the
vehicle is, to starboard, at a depth that keeps the seabed at least `min_altitude_m +
margin_m` below, and says so. At the handover, before the first path comes, it first holds
the heading it has for `straight_s` (what the frontseat and the mission handler's first path
both do: the vehicle goes on as it went), then circles. The circle is
flown along its clockwise tangent, turned toward the circle by the arctangent of the radial
error over a lookahead (line-of-sight guidance, with the circle for the line).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from schemas.nav import NavState

ALTITUDE_MARGIN_M = 2.0


@dataclass(frozen=True)
class HoldParams:
    radius_m: float = 30.0
    min_altitude_m: float = 5.0
    max_depth_m: float = 100.0
    straight_s: float = 30.0  # mission: straight on first, when nothing was flown yet


class OwnHold:
    """A circle started from one navigation fix, after a straight leg on its heading when
    `straight`; `command(nav)` is (heading, depth)."""

    def __init__(self, nav: NavState, params: HoldParams, straight: bool = False) -> None:
        self.p = params
        self.heading_rad = nav.heading_rad
        self.straight_until_s = nav.t_s + params.straight_s if straight else -math.inf
        self._circle(nav)

    def _circle(self, nav: NavState) -> None:
        r = self.p.radius_m
        params = self.p
        # Starboard of the vehicle: it turns in the way it is already going.
        self.center = (nav.north_m - r * math.sin(nav.heading_rad),
                       nav.east_m + r * math.cos(nav.heading_rad))
        self.depth_m = min(nav.depth_m, params.max_depth_m)
        self.lookahead_m = max(r / 2.0, 10.0)

    def command(self, nav: NavState) -> tuple[float, float]:
        if nav.t_s < self.straight_until_s:
            return self.heading_rad, self._safe(nav, self.depth_m)
        if math.isfinite(self.straight_until_s):
            self.straight_until_s = -math.inf
            self._circle(nav)  # from where the straight leg ended
        r = self.p.radius_m
        dn, de = nav.north_m - self.center[0], nav.east_m - self.center[1]
        around = math.atan2(de, dn)  # bearing from the centre to the vehicle
        outside_m = math.hypot(dn, de) - r
        # Clockwise, the tangent points a quarter turn past that bearing; outside, turn in.
        heading = (around + math.pi / 2 + math.atan2(outside_m, self.lookahead_m)) % (2 * math.pi)
        return heading, self._safe(nav, self.depth_m)

    def _safe(self, nav: NavState, depth: float) -> float:
        """Never closer to the seabed than the floor; shallower when it rises underneath."""
        if nav.altitude_m is None:
            return depth
        floor = nav.depth_m + nav.altitude_m - self.p.min_altitude_m - ALTITUDE_MARGIN_M
        return max(min(depth, floor), 0.0)
