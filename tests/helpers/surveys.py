"""Soundings of a scenario's world without the bus or the vehicle model: every lane flown
straight at the survey depth, pinging at the multibeam's rate, through the simulator's own
world and sonar (seabed roughness, targets, range noise)."""

from __future__ import annotations

import math

import numpy as np

from schemas.scenario import Scenario
from sim_frontseat.passes import pings_along_lines
from sim_frontseat.payload.multibeam import MultibeamSonar
from sim_frontseat.payload.world import World
from sim_frontseat.protocol.survey import lane_pieces


def lane_pings(scenario: Scenario, lanes: list[int] | None = None) -> list[np.ndarray]:
    """The soundings of each ping, lane after lane (`lanes`: those lanes only; default: the
    lanes the survey does not skip), with no sonar-off window."""
    sv = scenario.survey
    pieces = lane_pieces(sv.area, sv.lane_spacing, math.radians(sv.lane_heading))
    if lanes is None:
        lanes = [k for k in range(len(pieces)) if k not in sv.skip_lanes]
    sonar = MultibeamSonar(scenario.multibeam, World(scenario), scenario.seed)
    lines = [((a[0], a[1], sv.depth), (b[0], b[1], sv.depth)) for k in lanes for a, b in pieces[k]]
    return pings_along_lines(sonar, lines, scenario.vehicle.speed / scenario.multibeam.rate)


def small(scenario: Scenario, north_m: float = 100.0, east_m: float = 120.0) -> Scenario:
    """The same world over a smaller box from its corner, for quick tests."""
    survey = scenario.survey.model_copy(update={
        "area": [(0.0, 0.0), (0.0, east_m), (north_m, east_m), (north_m, 0.0)],
        "skip_lanes": [], "sonar_off": []})
    targets = [t for t in scenario.targets
               if 5 < t.center[0] < north_m - 5 and 5 < t.center[1] < east_m - 5]
    return scenario.model_copy(update={"survey": survey, "targets": targets})
