"""The programmed lawnmower survey: lanes over any simple polygon, at any lane heading.

Lanes are parallel lines `lane_spacing` apart across track, as few as cover the polygon's
width with no point more than half a spacing from a lane, centred on it; each line is clipped
to the polygon (an L-shape can cut one line into several pieces) and flown in alternate
directions. Lanes named in `skip_lanes` are left out.
The frontseat flies each lane with a run-in and a run-out, so it is straight and level when
it crosses the area's edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas.frontseat import SurveyLane, SurveyPlan
from schemas.scenario import Scenario

Point = tuple[float, float]


@dataclass(frozen=True)
class Leg:
    """A straight leg the frontseat follows: a lane piece or a transit between them."""

    start: Point
    end: Point
    kind: str  # "dive", "lane" or "transit"
    lane: int | None = None

    @property
    def length_m(self) -> float:
        return math.dist(self.start, self.end)


def lane_pieces(area: list[Point], spacing_m: float,
                heading_rad: float) -> list[list[tuple[Point, Point]]]:
    """For each lane number k, the pieces [(start, end), ...] of line k inside the area,
    each running along `heading_rad`."""
    poly = np.asarray(area, dtype=float)
    along = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    across = np.array([-math.sin(heading_rad), math.cos(heading_rad)])
    c = poly @ across
    a = poly @ along
    width = float(c.max() - c.min())
    count = max(1, math.ceil(width / spacing_m - 1e-9))
    lanes = []
    for k in range(count):
        offset = c.min() + (width - (count - 1) * spacing_m) / 2 + k * spacing_m
        crossings = []
        for i in range(len(poly)):
            j = (i + 1) % len(poly)
            if (c[i] > offset) != (c[j] > offset):
                f = (offset - c[i]) / (c[j] - c[i])
                crossings.append(a[i] + f * (a[j] - a[i]))
        crossings.sort()
        pieces = []
        for s0, s1 in zip(crossings[0::2], crossings[1::2], strict=False):
            p0 = offset * across + s0 * along
            p1 = offset * across + s1 * along
            pieces.append(((float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1]))))
        lanes.append(pieces)
    return lanes


def _extend(p: Point, direction: np.ndarray, by_m: float) -> Point:
    return (p[0] + direction[0] * by_m, p[1] + direction[1] * by_m)


def survey_legs(scenario: Scenario) -> list[Leg]:
    """The whole programmed mission: the dive leg, then lanes and transits, in order."""
    sv = scenario.survey
    heading = math.radians(sv.lane_heading)
    along = np.array([math.cos(heading), math.sin(heading)])
    run_m = 2.0 * scenario.vehicle.min_turn_radius
    skip = set(sv.skip_lanes)
    legs: list[Leg] = []
    forward = True
    for k, pieces in enumerate(lane_pieces(sv.area, sv.lane_spacing, heading)):
        if not pieces or k in skip:
            continue  # the vehicle turns into the next flown lane from where it is
        ordered = pieces if forward else [(e, s) for s, e in reversed(pieces)]
        direction = along if forward else -along
        for start, end in ordered:
            a = _extend(start, -direction, run_m)
            b = _extend(end, direction, run_m)
            if legs:
                legs.append(Leg(legs[-1].end, a, "transit"))
            legs.append(Leg(a, b, "lane", k))
        forward = not forward
    if not legs:
        raise ValueError("the survey has no lane inside the area")
    return [Leg(scenario.start, legs[0].start, "dive"), *legs]


def survey_plan(scenario: Scenario) -> SurveyPlan:
    """The programmed survey as the frontseat announces it: its area, depth and lanes."""
    lanes = [SurveyLane(lane=leg.lane, start_m=leg.start, end_m=leg.end)
             for leg in survey_legs(scenario) if leg.kind == "lane" and leg.lane is not None]
    origin = scenario.origin
    return SurveyPlan(
        area_m=list(scenario.survey.area), depth_m=scenario.survey.depth, start_m=scenario.start,
        lanes=lanes,
        origin_rad=None if origin is None else (math.radians(origin[0]), math.radians(origin[1])))
