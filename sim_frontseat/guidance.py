"""The frontseat's own guidance: line-of-sight along straight legs, the idle circle, and the
crab angle that holds a course over ground across a current.

A plain LOS law: aim at a point `lookahead` ahead of the vehicle's projection on the leg.
The vehicle's own turn-rate limit keeps every turn flyable.
"""

from __future__ import annotations

import math

# The most it steers across a current to hold a course: beyond it the water wins anyway.
MAX_CRAB_RAD = math.radians(60.0)


def along_and_cross(n: float, e: float, a: tuple[float, float],
                    b: tuple[float, float]) -> tuple[float, float, float]:
    """Distance along a->b from a, signed cross-track distance (+ to starboard), leg bearing."""
    dn, de = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dn, de) or 1e-9
    un, ue = dn / length, de / length
    rn, re = n - a[0], e - a[1]
    return rn * un + re * ue, -rn * ue + re * un, math.atan2(de, dn)


def leg_heading(n: float, e: float, a: tuple[float, float], b: tuple[float, float],
                lookahead_m: float) -> tuple[float, float]:
    """(heading to hold, distance left along the leg)."""
    s, cross, bearing = along_and_cross(n, e, a, b)
    length = math.dist(a, b)
    return (bearing - math.atan2(cross, lookahead_m)) % (2 * math.pi), length - s


def circle_heading(n: float, e: float, center: tuple[float, float], radius_m: float,
                   lookahead_m: float, clockwise: bool = True) -> float:
    """Heading that converges onto a circle and runs round it."""
    rn, re = n - center[0], e - center[1]
    r = math.hypot(rn, re) or 1e-9
    bearing_out = math.atan2(re, rn)
    tangent = bearing_out + (math.pi / 2 if clockwise else -math.pi / 2)
    # Outside the circle steer in, inside steer out; the sign follows the turn direction.
    correction = math.atan2(r - radius_m, lookahead_m)
    return (tangent + (correction if clockwise else -correction)) % (2 * math.pi)


def crab_angle(course_rad: float, heading_rad: float, surge_mps: float,
               velocity_mps: tuple[float, float] | None) -> float:
    """How far to starboard of the heading a course over ground lies in the current that the
    measured velocity over ground shows (it, less the surge along the heading): steer
    course - crab and the water's set across the course is cancelled. 0 without a measured
    velocity, or barely moving through the water."""
    if velocity_mps is None or surge_mps < 0.1:
        return 0.0
    current_n = velocity_mps[0] - surge_mps * math.cos(heading_rad)
    current_e = velocity_mps[1] - surge_mps * math.sin(heading_rad)
    # The current's part to starboard of the course, which the surge's part to port cancels.
    across = -current_n * math.sin(course_rad) + current_e * math.cos(course_rad)
    crab = math.asin(max(-1.0, min(1.0, across / surge_mps)))
    return max(-MAX_CRAB_RAD, min(MAX_CRAB_RAD, crab))
