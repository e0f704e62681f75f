"""Coverage in truth: the sonar cast from the true track. A lawnmower with a lane left out
leaves that lane's strip bare; the full one covers the area; pings are made only where the
payload would make them."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, example, given
from hypothesis import strategies as st

from schemas.frontseat import Mode
from scoring.coverage import ping_times, truth_coverage
from scoring.tracks import Track
from sim_frontseat.protocol.survey import lane_pieces
from sim_frontseat.random_worlds import random_world
from tests.helpers.budget import examples
from tests.helpers.reports import flat_world, lawnmower, report, rows_along
from tests.helpers.surveys import small

# 22 m above a flat seabed a 120 degree fan reaches 38 m to each side; lanes 40 m apart.
HALF_SWATH_M = 22.0 * math.tan(math.radians(60.0))


def _coverage(world, lanes=None, timeline=()):
    rows = rows_along(lawnmower(world, lanes))
    rep = report(world, rows, timeline=timeline)
    return truth_coverage(Track.of(rep), world, rep.timeline), rows


def _distance_to_lane(world, k, north, east):
    heading = math.radians(world.survey.lane_heading)
    (a, _), = lane_pieces(world.survey.area, world.survey.lane_spacing, heading)[k]
    return np.abs(-(north - a[0]) * math.sin(heading) + (east - a[1]) * math.cos(heading))


def _to_segment(north, east, a, b):
    v = b - a
    s = np.clip(((north - a[0]) * v[0] + (east - a[1]) * v[1]) / (v @ v), 0.0, 1.0)
    return np.hypot(north - a[0] - s * v[0], east - a[1] - s * v[1])


def _abeam(north, east, a, b, margin_m=3.6):
    """Distance from the line a-b of the points abeam of it (their foot on it `margin_m`
    inside its ends); inf for the others."""
    v = b - a
    length = math.hypot(*v)
    s = ((north - a[0]) * v[0] + (east - a[1]) * v[1]) / length
    side = np.abs(-(north - a[0]) * v[1] + (east - a[1]) * v[0]) / length
    return np.where((s >= margin_m) & (s <= length - margin_m), side, np.inf)


@examples(8)
@given(heading=st.floats(0.0, 180.0), pick=st.integers(0, 100))
def test_a_skipped_lane_leaves_its_strip_bare(heading, pick):
    world = flat_world(survey={"lane_heading": heading, "lane_spacing": 50.0})
    count = len(lane_pieces(world.survey.area, 50.0, math.radians(heading)))
    inner = [k for k in range(1, count - 1) if len(lane_pieces(
        world.survey.area, 50.0, math.radians(heading))[k]) == 1]
    assume(inner)
    skip = inner[pick % len(inner)]
    lanes = [k for k in range(count) if k != skip]
    cov, _ = _coverage(world, lanes)
    near = _distance_to_lane(world, skip, cov.centers_n_m, cov.centers_e_m)
    # The neighbours' fans reach to within 50 - 38 = 12 m of the skipped line: a cell whose
    # centre is within 12 - 3.6 m (half a 5 m cell's diagonal) of it holds no sounding, but
    # where a transit between lanes sweeps over the strip.
    wp = np.asarray(lawnmower(world, lanes))[:, :2]
    transits = [(wp[i], wp[i + 1]) for i in range(1, len(wp) - 1, 2)]
    swept = np.zeros_like(near, dtype=bool)
    for a, b in transits:
        swept |= _to_segment(cov.centers_n_m, cov.centers_e_m, a, b) < HALF_SWATH_M + 4.0
    bare = cov.inside & (near < 50.0 - HALF_SWATH_M - 3.6) & ~swept
    assert bare.any() and not cov.covered[bare].any()
    # Beside the flown lanes (run-outs included, not past their ends: a slanting edge leaves
    # a corner bare there), but for the strip just given, all is covered.
    beside = np.full(near.shape, np.inf)
    for i in range(0, len(wp) - 1, 2):
        beside = np.minimum(beside, _abeam(cov.centers_n_m, cov.centers_e_m, wp[i], wp[i + 1]))
    flown = cov.inside & (near > 50.0 - HALF_SWATH_M + 3.6) & (beside < HALF_SWATH_M - 3.6)
    assert cov.covered[flown].all()
    assert cov.percent() < 100.0 - 100.0 * bare.sum() / cov.cells + 1e-9


def test_the_full_lawnmower_covers_the_area():
    cov, _ = _coverage(flat_world())
    assert cov.percent() > 99.0
    assert cov.pings_cast < cov.pings  # and it did not cast every ping to say so


def test_no_ping_in_a_sonar_off_window_nor_on_the_surface():
    world = flat_world(survey={"sonar_off": [[50.0, 120.0]]})
    rows = rows_along(lawnmower(world))
    rep = report(world, rows, timeline=[(300.0, Mode.SURFACE), (350.0, Mode.ENDED)])
    t = ping_times(Track.of(rep), world, rep.timeline)
    assert len(t) > 0 and not ((t >= 50.0) & (t < 120.0)).any() and not (t >= 300.0).any()
    assert np.allclose(np.diff(t[t < 50.0]), 1.0 / world.multibeam.rate)
    # ... and the window leaves bare a stretch of the strip west of the first lane (20 m
    # east), where no other lane's fan reaches (the next, 40 m east, reaches 38 m).
    cov = truth_coverage(Track.of(rep), world, rep.timeline)
    lane = cov.inside & (cov.centers_e_m < 20.0)
    # The lane runs north from 30 m short of the area at the vehicle's speed.
    at = lambda t_s: world.vehicle.speed * t_s - 30.0  # noqa: E731
    silent = lane & (cov.centers_n_m > at(50.0) + 5) & (cov.centers_n_m < at(120.0) - 5)
    assert silent.any() and not cov.covered[silent].any()
    assert cov.covered[lane & (cov.centers_n_m < at(50.0) - 5)].all()


def test_a_shallow_track_pings_nothing():
    world = flat_world()
    rows = rows_along(lawnmower(world, depth_m=0.5))
    rep = report(world, rows)
    assert len(ping_times(Track.of(rep), world, rep.timeline)) == 0


@examples(6)
@given(seed=st.integers(0, 2**31))
@example(seed=316)  # the reach of the last fan cast, scaled by altitude, was no bound
def test_pings_left_uncast_over_covered_ground_change_nothing(seed):
    # A random world's survey with its lane skipped, then every lane flown again (the fills
    # and passes of a mission fly over covered ground), then the skipped one: the pings over
    # ground already covered are not cast, and the coverage is what casting them all gives.
    world = small(random_world(seed), 90.0, 110.0)
    every = list(range(len(lane_pieces(world.survey.area, world.survey.lane_spacing,
                                       math.radians(world.survey.lane_heading)))))
    flown = lawnmower(world)
    rows = rows_along([*flown, *lawnmower(world, every[::-1]), *flown])
    track = Track.of(report(world, rows))
    quick = truth_coverage(track, world, [])
    full = truth_coverage(track, world, [], skip_covered=False)
    assert quick.pings_cast < 0.8 * full.pings_cast
    assert np.array_equal(quick.covered, full.covered)
