"""The water's set, as the follower learns it from its navigation: the steady current it
crabs against. The heading that makes good a course is the course turned into the current by
the crab angle that current asks for at that course.

The estimate trusts the crab, not the speed through the water: the part of the velocity over
ground that is sideways of the heading is the current's part across the vehicle (there is no
lateral motion through the water), whatever the velocity's scale; only turning the estimate
into a crab uses the surge. Each fix so measures the current along one direction, and the
estimate moves only along it: a leg teaches the current across it, a turn the rest. Kept in
the earth frame, where the current is steady, the estimate needs no new learning when the
heading swings (the crab does change as it swings, and is worked out for the course asked).
"""

from __future__ import annotations

import math

from schemas.nav import NavState

TWO_PI = 2.0 * math.pi
# A crab below this is no current to steer for (the navigation's rounding, a chord's lag in
# a turn): the estimate then learns none, and in still water it stays exactly zero, so that
# still-water setpoints are what the law alone gives. The integral takes what is left.
CRAB_THRESHOLD_RAD = 0.01
# Never crab more than the steepest current a scenario may have asks for (80 % of the speed,
# schemas/scenario.py): a bad estimate or a near-stopped vehicle cannot swing the heading
# round.
MAX_CROSS_SHARE = 0.8
MIN_SURGE_MPS = 0.3  # below this the surge through the water is no measure of the crab


def wrap_rad(a: float) -> float:
    """An angle in [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


class CurrentEstimate:
    """The current [north, east] m/s, from the navigation's velocity over ground; `crab_rad`
    turns a course into the heading that makes it good."""

    def __init__(self, time_constant_s: float = 10.0) -> None:
        # Slow against a turn (a 15 m turn at 1.5 m/s swings a quarter round in 16 s): a
        # quicker estimate was measured to hold arcs worse, not better.
        self.time_constant_s = time_constant_s
        self.north_mps = 0.0
        self.east_mps = 0.0
        self._last_t: float | None = None

    def update(self, nav: NavState) -> None:
        """Learn from one fix; a fix without velocity over ground leaves the estimate held
        (a bottom lock lost for a while does not make the current go away)."""
        vn, ve = nav.velocity_north_mps, nav.velocity_east_mps
        if vn is None or ve is None:
            return
        crab = wrap_rad(nav.course_rad() - nav.heading_rad)
        # Starboard of the heading; the ground velocity's part along it is the current's.
        side_n, side_e = -math.sin(nav.heading_rad), math.cos(nav.heading_rad)
        across = side_n * vn + side_e * ve if abs(crab) >= CRAB_THRESHOLD_RAD else 0.0
        if self._last_t is None:
            gain = 1.0  # the first fix is all there is: crab for it from the start
        else:
            dt = max(nav.t_s - self._last_t, 0.0)
            gain = 1.0 - math.exp(-dt / self.time_constant_s)
        self._last_t = nav.t_s
        miss = across - (side_n * self.north_mps + side_e * self.east_mps)
        if miss != 0.0:
            self.north_mps += gain * miss * side_n
            self.east_mps += gain * miss * side_e

    def crab_rad(self, course_rad: float, surge_mps: float) -> float:
        """The crab to hold on `course_rad` at `surge_mps` through the water: the heading to
        steer is the course less it. Exactly 0.0 while no current is known."""
        if self.north_mps == 0.0 and self.east_mps == 0.0:
            return 0.0
        # The current's part across the course must be cancelled by the surge's.
        across = -self.north_mps * math.sin(course_rad) + self.east_mps * math.cos(course_rad)
        share = across / max(surge_mps, MIN_SURGE_MPS)
        return math.asin(max(-MAX_CROSS_SHARE, min(MAX_CROSS_SHARE, share)))
