"""The limits as flown (report.limits) against the vehicle's (scenario.vehicle), and the
times the frontseat fell back to its idle circle (LOITER) from the timeline.
"""

from __future__ import annotations

from schemas.frontseat import Mode
from schemas.report import MissionReport
from schemas.scenario import VehicleSpec
from schemas.score import LimitScore
from schemas.timeline import TimelineEntry

# What may be flown beyond a limit without breaking it: little. The flight record rounds to
# 1e-4 m/s and 1 mm, and our simulated vehicle holds the limits hard (it clamps its vertical
# speed at the limit, its depth loop is overdamped, and the envelope keeps setpoints 1.5 m
# clear of min_altitude), so a small excess is a real break. What is allowed: 1 % of the
# vertical speed, for a frontseat of someone else's (DUNE) whose rate is its own filter's
# estimate; 0.1 m of altitude, about one std of the roughest random seabed, which the
# altimeter reads and the envelope's smooth seabed does not; 0.1 m of depth likewise.
VERTICAL_SPEED_TOLERANCE = 0.01  # fraction of max_vertical_speed
ALTITUDE_TOLERANCE_M = 0.1
DEPTH_TOLERANCE_M = 0.1


def limits(report: MissionReport, vehicle: VehicleSpec) -> list[LimitScore]:
    flown = report.limits
    vs_tol = VERTICAL_SPEED_TOLERANCE * vehicle.max_vertical_speed
    vs = None if flown is None else flown.max_vertical_speed
    alt = None if flown is None else flown.min_altitude
    depth = None if flown is None else flown.max_depth
    return [
        LimitScore(name="max_vertical_speed", limit=vehicle.max_vertical_speed, flown=vs,
                   tolerance=vs_tol, kept=vs is None or vs <= vehicle.max_vertical_speed + vs_tol),
        LimitScore(name="min_altitude", limit=vehicle.min_altitude, flown=alt,
                   tolerance=ALTITUDE_TOLERANCE_M,
                   kept=alt is None or alt >= vehicle.min_altitude - ALTITUDE_TOLERANCE_M),
        LimitScore(name="max_depth", limit=vehicle.max_depth, flown=depth,
                   tolerance=DEPTH_TOLERANCE_M,
                   kept=depth is None or depth <= vehicle.max_depth + DEPTH_TOLERANCE_M),
    ]


def loiters(timeline: list[TimelineEntry]) -> list[TimelineEntry]:
    return [e for e in timeline if e.mode is Mode.LOITER]
