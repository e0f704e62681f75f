"""The simulated payload: the scenario's seabed and targets, seen by the multibeam and the
altimeter of whichever vehicle flies over them.

Fed by navigation alone (position, depth, heading, mission time, and whether the frontseat
has the sonar on), so our simulated frontseat runs it in its own step and any other frontseat
(DUNE) through the payload service. Pure: no bus and no clock.
"""

from __future__ import annotations

import math

import numpy as np

from schemas.multibeam import MultibeamPing
from schemas.scenario import Scenario
from sim_frontseat.payload.multibeam import MultibeamSonar, PlacedPose
from sim_frontseat.payload.world import World

SONAR_MIN_DEPTH_M = 1.0  # the transducers must be under water


class Payload:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.world = World(scenario)
        self.multibeam = MultibeamSonar(scenario.multibeam, self.world, scenario.seed)
        self.period_s = 1.0 / scenario.multibeam.rate
        self.pings = 0  # the last ping's number
        self._next_s = 0.0

    def altitude_m(self, north_m: float, east_m: float, depth_m: float) -> float:
        """The altimeter: height above whatever is directly below (seabed or a target's top)."""
        return max(float(self.world.depth_below(north_m, east_m)) - depth_m, 0.0)

    def sonar_on(self, t_s: float, depth_m: float) -> bool:
        return depth_m >= SONAR_MIN_DEPTH_M and not any(
            t0 <= t_s < t1 for t0, t1 in self.scenario.survey.sonar_off)

    def due(self, t_s: float, depth_m: float, running: bool = True) -> bool:
        """Whether a ping belongs to mission time `t_s`: the sonar pings once each period
        (at the first fix of the period), while the frontseat runs it (`running`: not on
        the surface); counts it when so."""
        if t_s < self._next_s - 1e-9:
            return False
        # The next period's start; after a gap in the feed, the one after this fix.
        self._next_s = max(self._next_s + self.period_s,
                           (math.floor(t_s / self.period_s + 1e-9) + 1) * self.period_s)
        if not (running and self.sonar_on(t_s, depth_m)):
            return False
        self.pings += 1
        return True

    def sound(self, t_s: float, north_m: float, east_m: float, depth_m: float,
              heading_rad: float, placed: PlacedPose | None = None,
              position_sigma_m: float | None = None) -> MultibeamPing:
        """The ping just counted by `due`, cast from this pose (the truth); its soundings and
        its own pose are placed from `placed`, the navigation's [north, east, heading] (None:
        the same pose, for a frontseat whose navigation is all we know of it), with the
        uncertainty the navigation states of it."""
        pts = self.multibeam.ping(north_m, east_m, depth_m, heading_rad, placed)
        if placed is not None:
            north_m, east_m, heading_rad = placed
        return MultibeamPing(t_s=t_s, seq=self.pings, north_m=north_m, east_m=east_m,
                             depth_m=depth_m, heading_rad=heading_rad,
                             beams=self.scenario.multibeam.beams,
                             position_sigma_m=position_sigma_m,
                             soundings=pts.astype(np.float32))
