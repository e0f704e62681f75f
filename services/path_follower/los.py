"""Integral line-of-sight guidance (after Fossen; Borhaug, Pavlov and Pettersen, 2008).

Project the vehicle onto the path and aim at the point `lookahead` ahead of that projection on
the path's tangent: the heading is the tangent's, corrected by the cross-track error through
a lookahead-scaled arctangent. (Aiming along a chord to a point further round a curve
cuts the corner by metres; the tangent leaves a few decimetres, which the integral takes.)
The integral state grows while the vehicle sits off the path, so a steady current leaves no
steady offset; its rate shrinks with the error, which bounds the wind-up.

The law asks for a course over ground; in a current the heading that makes it good is turned
into the current by the crab (`crab_rad`, from current.py), so the integral is left only
what the crab's estimate misses, and the law's reply in still water is unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from services.path_follower.path import Polyline

TANGENT_M = 1.0  # the path's direction is taken over this much of it: its point spacing


@dataclass(frozen=True)
class LosParams:
    lookahead_m: float = 25.0
    integral_gain: float = 0.3  # sigma: how strongly the integral state shifts the aim
    integral_limit_m: float = 30.0  # the integral state never exceeds this
    acceptance_m: float = 5.0  # the path is done this close to its end
    search_window_m: float = 60.0  # how far along the path projection may move per update


@dataclass(frozen=True)
class Guidance:
    heading_rad: float  # to steer: the course less the crab
    course_rad: float  # over ground, as the law asks for it
    depth_m: float
    along_m: float
    cross_track_m: float
    done: bool


class IntegralLos:
    """Follows one path; call `update` at a steady rate with the vehicle's position."""

    def __init__(self, path: Polyline, params: LosParams = LosParams()) -> None:
        self.path = path
        self.p = params
        self.along_m = 0.0
        self.integral_m = 0.0
        self._last_t: float | None = None

    def update(self, t_s: float, north_m: float, east_m: float,
               crab_rad: Callable[[float], float] | None = None) -> Guidance:
        """`crab_rad(course)`: the crab the current asks for on that course (None: none)."""
        p, path = self.p, self.path
        dt = 0.0 if self._last_t is None else max(t_s - self._last_t, 0.0)
        self._last_t = t_s
        s, e = path.project(north_m, east_m, self.along_m, p.search_window_m)
        self.along_m = max(s, self.along_m - 1.0)  # never jump backwards along the path
        delta = p.lookahead_m
        # d(integral)/dt = delta * e / ((e + sigma * integral)^2 + delta^2)
        shifted = e + p.integral_gain * self.integral_m
        self.integral_m += dt * delta * e / (shifted * shifted + delta * delta)
        lim = p.integral_limit_m
        self.integral_m = max(-lim, min(lim, self.integral_m))
        shifted = e + p.integral_gain * self.integral_m
        tangent = path.bearing(self.along_m, self.along_m + TANGENT_M)
        course = (tangent - math.atan2(shifted, delta)) % (2 * math.pi)
        heading = course
        crab = 0.0 if crab_rad is None else crab_rad(course)
        if crab != 0.0:  # skipped, not subtracted, at none: still water's bits unchanged
            heading = (course - crab) % (2 * math.pi)
        depth = float(path.at(self.along_m)[2])
        end = path.points[-1]
        near_end = math.hypot(end[0] - north_m, end[1] - east_m) <= p.acceptance_m
        done = path.length - self.along_m <= p.acceptance_m or (
            near_end and self.along_m > path.length / 2)
        return Guidance(heading, course, depth, self.along_m, e, done)
