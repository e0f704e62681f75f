"""Soundings of a scenario's world without the bus or the vehicle model: every lane flown
straight at the survey depth, pinging at the multibeam's rate, through the simulator's own
world and sonar (seabed roughness, targets, range noise)."""

from __future__ import annotations

import math

import numpy as np

from schemas.scenario import Scenario
from sim_frontseat.multibeam import MultibeamSonar
from sim_frontseat.survey import lane_pieces
from sim_frontseat.world import World


def lane_pings(scenario: Scenario, lanes: list[int] | None = None) -> list[np.ndarray]:
    """The soundings of each ping, lane after lane (`lanes`: those lanes only; default: the
    lanes the survey does not skip), with no sonar-off window."""
    sv = scenario.survey
    heading = math.radians(sv.lane_heading)
    pieces = lane_pieces(sv.area, sv.lane_spacing, heading)
    if lanes is None:
        lanes = [k for k in range(len(pieces)) if k not in sv.skip_lanes]
    world = World(scenario)
    sonar = MultibeamSonar(scenario.multibeam, world, scenario.seed)
    step = scenario.vehicle.speed / scenario.multibeam.rate
    out = []
    for k in lanes:
        for a, b in pieces[k]:
            length = math.dist(a, b)
            for s in np.arange(0.0, length + step / 2, step):
                f = s / max(length, 1e-9)
                n, e = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
                out.append(sonar.ping(n, e, sv.depth, heading).astype(np.float32))
    return out


def small(scenario: Scenario, north_m: float = 100.0, east_m: float = 120.0) -> Scenario:
    """The same world over a smaller box from its corner, for quick tests."""
    survey = scenario.survey.model_copy(update={
        "area": [(0.0, 0.0), (0.0, east_m), (north_m, east_m), (north_m, 0.0)],
        "skip_lanes": [], "sonar_off": []})
    targets = [t for t in scenario.targets
               if 5 < t.center[0] < north_m - 5 and 5 < t.center[1] < east_m - 5]
    return scenario.model_copy(update={"survey": survey, "targets": targets})
