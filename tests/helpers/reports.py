"""Synthetic mission reports for the scoring tests: a true track flown along waypoints at 1 Hz
rows, the navigation the vehicle believed (the truth plus any error the test asks for), the
targets it reported, and the limits and timeline that go with them; no mission is flown.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from schemas.frontseat import Mode
from schemas.report import (
    Coverage,
    FlownLimits,
    Handover,
    MissionReport,
    ReportTarget,
    Timings,
)
from schemas.scenario import Scenario
from schemas.timeline import TimelineEntry
from sim_frontseat.payload.world import World
from sim_frontseat.protocol.survey import lane_pieces

Waypoint = tuple[float, float, float]  # [north, east, depth], m


def rows_along(waypoints: Sequence[Waypoint], speed_mps: float = 1.5, t0_s: float = 0.0,
               row_s: float = 1.0, phase_s: float = 0.0) -> np.ndarray:
    """(K, 4) rows [t, north, east, depth], one each `row_s`, flown along the waypoints at
    `speed_mps` horizontally (depth changes linearly along each leg); `phase_s` shifts where
    the first row falls, so a row need not land on the point a test looks at."""
    w = np.asarray(waypoints, dtype=float)
    step = np.hypot(np.diff(w[:, 0]), np.diff(w[:, 1]))
    run = np.concatenate([[0.0], np.cumsum(step)])
    t = np.arange(phase_s, run[-1] / speed_mps + 1e-9, row_s)
    s = t * speed_mps
    cols = [np.interp(s, run, w[:, k]) for k in range(3)]
    return np.column_stack([t0_s + t, *cols])


def lawnmower(scenario: Scenario, lanes: Sequence[int] | None = None,
              depth_m: float | None = None, run_out_m: float = 30.0) -> list[Waypoint]:
    """The survey's lanes (default: those it does not skip) at the survey depth, flown in
    alternate directions, each on from the area's edge by `run_out_m` (as the frontseat
    runs in and out of them) and joined by straight legs."""
    sv = scenario.survey
    pieces = lane_pieces(sv.area, sv.lane_spacing, math.radians(sv.lane_heading))
    if lanes is None:
        lanes = [k for k in range(len(pieces)) if k not in sv.skip_lanes]
    depth = sv.depth if depth_m is None else depth_m
    out: list[Waypoint] = []
    along = np.array([math.cos(math.radians(sv.lane_heading)),
                      math.sin(math.radians(sv.lane_heading))]) * run_out_m
    for n, k in enumerate(lanes):
        for a, b in pieces[k]:
            a, b = np.asarray(a) - along, np.asarray(b) + along
            ends = (a, b) if n % 2 == 0 else (b, a)
            out += [(float(p[0]), float(p[1]), depth) for p in ends]
    return out


def report(scenario: Scenario, rows: np.ndarray, *,
           nav_error: Callable[[np.ndarray], np.ndarray] | None = None,
           targets: Sequence[dict] = (), timeline: Sequence[tuple[float, Mode]] = (),
           navigation: bool = True, final_pct: float = 100.0) -> MissionReport:
    """A completed mission's report over the true `rows`. `nav_error(rows)`: (K, 2) [north,
    east] m the navigation is off by at each row (default none); `targets`: ReportTarget
    fields (id, center, found_t; the rest defaulted); `timeline`: (t, mode) after DIVE at 0."""
    t, n, e, d = rows.T
    course = np.degrees(np.arctan2(np.diff(e), np.diff(n))) % 360.0
    heading = np.append(course, course[-1]) if len(course) else np.zeros(len(t))
    altitude = World(scenario).depth_below(n, e) - d
    error = np.zeros((len(t), 2)) if nav_error is None else np.asarray(nav_error(rows))
    nav = np.column_stack([t, n + error[:, 0], e + error[:, 1]])
    rate = np.abs(np.diff(d) / np.diff(t)) if len(t) > 1 else np.zeros(1)
    entries = [TimelineEntry(t=0.0, mode=Mode.DIVE, reason="mission start")]
    entries += [TimelineEntry(t=at, mode=m, reason="test") for at, m in timeline]
    reported = reported_targets(targets)
    return MissionReport(
        scenario=scenario.name, result="completed", reason="test",
        handover=Handover(survey_end_t=None, first_setpoint_t=None, deadline=10.0, met=True),
        targets=reported, gaps=[], plan=[],
        trajectory=[(float(a), float(b), float(c), float(x), float(y), float(z))
                    for a, b, c, x, y, z in zip(t, n, e, d, altitude, heading, strict=True)],
        navigation=[tuple(map(float, r)) for r in nav] if navigation else [],
        coverage=Coverage(survey_pct=final_pct, final_pct=final_pct),
        limits=FlownLimits(max_vertical_speed=float(rate.max()) if len(rate) else 0.0,
                           min_altitude=float(altitude.min()), max_depth=float(d.max())),
        timings=Timings(detect_s=None, first_plan_s=None, total_plan_s=None, wall_s=1.0,
                        speed=1.0),
        timeline=entries)


def reported_targets(targets: Sequence[dict]) -> list[ReportTarget]:
    """Reported targets of the given fields (id, center, found_t), the rest defaulted."""
    return [ReportTarget(**{"size": (4.0, 2.0, 2.0), "yaw": 0.0, "top_depth": 20.0,
                            "points": 100, "found_in": "survey", **x}) for x in targets]


def flat_world(**changes) -> Scenario:
    """A flat seabed 30 m deep without roughness (so the true tops are exact), 120 x 160 m,
    lanes 40 m apart north-south at 8 m, 120 degree swath: lanes overlap by half a swath."""
    base = {"name": "flat", "seed": 1, "start": [-20.0, 0.0],
            "seabed": {"depth": 30.0, "roughness": 0.0},
            "survey": {"area": [[0.0, 0.0], [0.0, 160.0], [120.0, 160.0], [120.0, 0.0]],
                       "depth": 8.0, "lane_spacing": 40.0, "lane_heading": 0.0},
            "inspection": {"target_clearance": 10.0}}
    for k, v in changes.items():
        base[k] = {**base[k], **v} if isinstance(base.get(k), dict) else v
    return Scenario.model_validate(base)
