"""Inspection in truth: a pass counts only where the TRUE track went over the true target at
its clearance depth, whatever the navigation believed."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scoring import score
from scoring.inspection import closest_pass
from scoring.tracks import Track
from tests.helpers.reports import flat_world, lawnmower, report, rows_along

CENTRE = (60.0, 80.0)
# The flat world is 30 m deep; a 3 m box's top is at 27 m, its clearance 10 m: 17 m.
CLEARANCE_DEPTH_M = 17.0
BOX = {"kind": "box", "center": list(CENTRE), "size": [10.0, 4.0, 3.0], "yaw": 0.0}


def _pass_line(offset_m: float, heading_rad: float, depth_m: float, half_m: float = 40.0):
    """Waypoints of a straight pass `offset_m` to the side of the centre, along heading."""
    along = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    side = np.array([-along[1], along[0]]) * offset_m
    a, b = np.array(CENTRE) + side - half_m * along, np.array(CENTRE) + side + half_m * along
    return [(a[0], a[1], depth_m), (b[0], b[1], depth_m)]


def _track(waypoints, phase_s=0.0):
    return Track.of(report(flat_world(targets=[BOX]), rows_along(waypoints, phase_s=phase_s)))


@settings(max_examples=60, deadline=None)
@given(offset=st.floats(0.0, 12.0), heading=st.floats(0.0, 2 * math.pi),
       phase=st.floats(0.0, 1.0), depth_off=st.floats(-1.9, 1.9))
def test_the_closest_pass_is_measured_between_rows(offset, heading, phase, depth_off):
    p = closest_pass(_track(_pass_line(offset, heading, CLEARANCE_DEPTH_M + depth_off), phase),
                     *CENTRE, CLEARANCE_DEPTH_M)
    # Rows are 1.5 m apart, yet the distance is the line's, not the nearest row's.
    assert p.distance_m is not None and abs(p.distance_m - offset) < 1e-6
    assert abs(p.depth_error_m - depth_off) < 1e-6
    if abs(offset - 2.0) > 1e-9:  # at 2 m exactly, either way is float noise
        assert p.inspected == (offset < 2.0)


@settings(max_examples=40, deadline=None)
@given(offset=st.floats(0.0, 5.0), depth_off=st.floats(2.2, 8.0), up=st.booleans())
def test_a_pass_out_of_the_depth_band_is_no_inspection(offset, depth_off, up):
    depth = CLEARANCE_DEPTH_M + (-depth_off if up else depth_off)
    p = closest_pass(_track(_pass_line(offset, 0.3, depth)), *CENTRE, CLEARANCE_DEPTH_M)
    assert p.distance_m is None and not p.inspected


@settings(max_examples=40, deadline=None)
@given(reach_m=st.floats(5.0, 30.0))
def test_only_the_part_of_a_slope_in_the_band_counts(reach_m):
    # Descending along the north axis, it is at the clearance depth `reach_m` short of the
    # centre and below the band (by 2 m) a little later: it is over the centre 5 m too deep.
    slope = 2.0 / 10.0
    start = (CENTRE[0] - reach_m - 30.0, CENTRE[1], CLEARANCE_DEPTH_M - 30.0 * slope)
    end = (CENTRE[0] + 20.0, CENTRE[1], CLEARANCE_DEPTH_M + (reach_m + 20.0) * slope)
    p = closest_pass(_track([start, end]), *CENTRE, CLEARANCE_DEPTH_M)
    # The band ends 2 m deeper than the clearance depth: 10 m further along.
    assert abs(p.distance_m - max(reach_m - 10.0, 0.0)) < 1e-6
    assert p.inspected == (reach_m <= 12.0)


def _mission(offset_m: float):
    """Survey, then a pass along the box at its clearance depth, `offset_m` east of it in
    truth; the navigation believes it flew right over the box all along."""
    world = flat_world(targets=[BOX])
    survey = lawnmower(world)
    last = survey[-1]
    line = _pass_line(offset_m, 0.0, CLEARANCE_DEPTH_M)
    descend = (line[0][0] - 60.0, line[0][1], world.survey.depth)  # 9 m in 60 m: 0.225 m/s
    rows = rows_along([*survey, (last[0], last[1], world.survey.depth), descend, *line])
    flying_pass = rows[:, 0] > rows[-1, 0] - 80.0 / 1.5 - 45.0
    err = lambda r: np.column_stack([np.zeros(len(r)), np.where(flying_pass, -offset_m, 0.0)])  # noqa: E731
    rep = report(world, rows, nav_error=err,
                 targets=[{"id": 3, "center": CENTRE, "found_t": 50.0}])
    return rep, world


def test_a_pass_that_missed_the_target_in_truth_fails():
    rep, world = _mission(3.0)
    nav = np.asarray(rep.navigation)
    # What the vehicle believed: right over the box on its pass.
    assert np.abs(nav[-40:, 2] - CENTRE[1]).max() < 1e-6
    s = score(rep, world)
    assert not s.passed and s.inspected == 0
    assert abs(s.targets[0].pass_distance_m - 3.0) < 1e-6
    assert any("not inspected" in r for r in s.reasons)
    assert s.targets[0].found  # found it, but never went over it


def test_a_pass_over_the_target_in_truth_passes():
    rep, world = _mission(0.0)
    s = score(rep, world)
    assert s.passed, s.reasons
    assert s.inspected == 1 and s.targets[0].pass_distance_m < 1e-6
    assert abs(s.targets[0].pass_depth_error_m) < 1e-6
