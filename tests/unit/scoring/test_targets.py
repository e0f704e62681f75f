"""Targets found in truth: a report matches a true target within its size plus the
navigation's error when it was found; anything else reported is a false detection."""

from __future__ import annotations

import functools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scoring.targets import match, recall_by_height
from scoring.tracks import Track
from tests.helpers.reports import flat_world, report, reported_targets, rows_along

BOX = {"kind": "box", "center": [60.0, 80.0], "size": [10.0, 4.0, 3.0], "yaw": 30.0}
CYLINDER = {"kind": "cylinder", "center": [20.0, 20.0], "radius": 2.0, "height": 0.8}
WORLD = flat_world(targets=[BOX, CYLINDER])
ROWS = rows_along([(0.0, 40.0, 8.0), (120.0, 40.0, 8.0), (120.0, 120.0, 8.0)])


@functools.cache
def _track(drift_mps: float = 0.0):
    """The navigation drifting east by drift_mps from the start."""
    err = lambda r: np.column_stack([np.zeros(len(r)), drift_mps * r[:, 0]])  # noqa: E731
    return Track.of(report(WORLD, ROWS, nav_error=err))


def _report_targets(*centres_found):
    return reported_targets([{"id": 10 + k, "center": c, "found_t": t}
                             for k, (c, t) in enumerate(centres_found)])


@settings(max_examples=60, deadline=None)
@given(north=st.floats(-200.0, 300.0), east=st.floats(-200.0, 300.0))
def test_a_report_near_no_true_target_is_a_false_detection(north, east):
    nearest = min(math.dist((north, east), t.center) for t in WORLD.targets)
    if nearest < 6.0:  # within the box's size (5 m) of a true target, or near it
        return
    matches, false = match(WORLD.targets, _report_targets(((north, east), 30.0)), _track())
    assert matches == {}
    assert len(false) == 1 and false[0].report_id == 10 and false[0].duplicate_of is None
    assert abs(false[0].nearest_true_m - nearest) < 1e-9


@settings(max_examples=40, deadline=None)
@given(bearing=st.floats(0.0, 2 * math.pi), off=st.floats(0.1, 4.9))
def test_a_second_report_of_a_found_target_counts_as_false(bearing, off):
    near = (60.0 + off * math.cos(bearing), 80.0 + off * math.sin(bearing))
    exact = (60.0, 80.0)
    matches, false = match(WORLD.targets, _report_targets((near, 30.0), (exact, 40.0)),
                           _track())
    assert set(matches) == {0} and matches[0].report == 1  # the closer one is the match
    assert [f.report_id for f in false] == [10] and false[0].duplicate_of == 0


@settings(max_examples=40, deadline=None)
@given(found_t=st.floats(60.0, 130.0), frac=st.floats(0.05, 0.95))
def test_the_navigation_error_when_found_widens_the_match(found_t, frac):
    drift_mps = 0.05
    error = drift_mps * found_t  # 3-6.5 m east at found_t (the track ends at 133 s)
    # A report off by the box's size (5 m) and a part of the navigation's error then.
    off = 5.0 + frac * error
    seen = ((60.0, 80.0 + off), found_t)
    matches, _ = match(WORLD.targets, _report_targets(seen), _track(drift_mps))
    assert 0 in matches and abs(matches[0].nav_error_m - error) < 1e-6
    matches, false = match(WORLD.targets, _report_targets(seen), _track(0.0))
    assert 0 not in matches and len(false) == 1  # with a perfect navigation, too far


def test_a_cylinder_matches_within_its_radius():
    inside, outside = ((21.9, 20.0), 10.0), ((20.0, 22.1), 10.0)
    assert 1 in match(WORLD.targets, _report_targets(inside), _track())[0]
    assert 1 not in match(WORLD.targets, _report_targets(outside), _track())[0]


def test_as_many_true_targets_as_possible_are_matched():
    # Report A is near both; report B only near the box. Greedy by distance would give the box
    # to A and leave B false; the assignment gives each its own.
    a = ((56.0, 78.0), 10.0)  # 4.5 m from the box centre
    b = ((62.0, 84.0), 10.0)
    targets = [BOX, {**BOX, "center": [52.0, 76.0]}]
    world = flat_world(targets=targets)
    matches, false = match(world.targets, _report_targets(a, b), _track())
    assert len(matches) == 2 and false == []


def test_recall_is_told_by_height():
    bands = recall_by_height([0.8, 0.9, 3.5, 3.6, 7.0], [True, False, True, True, False])
    by_low = {(b.min_height_m, b.max_height_m): b for b in bands}
    low = next(b for b in bands if b.min_height_m <= 0.8 < (b.max_height_m or math.inf))
    assert low.targets == 2 and low.found == 1 and low.recall == 0.5
    mid = next(b for b in bands if b.min_height_m <= 3.5 < (b.max_height_m or math.inf))
    assert mid.targets == 2 and mid.recall == 1.0
    tall = next(b for b in bands if b.min_height_m <= 7.0 < (b.max_height_m or math.inf))
    assert tall.recall == 0.0
    assert sum(b.targets for b in by_low.values()) == 5
    assert all(b.recall is None for b in bands if b.targets == 0)
