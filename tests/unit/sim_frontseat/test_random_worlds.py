"""The random-world generator the claims are checked on: valid, reproducible, varied, and
within the ranges it promises."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from schemas.scenario import Scenario
from sim_frontseat.protocol.survey import lane_pieces, survey_legs
from sim_frontseat.random_worlds import random_world


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_every_world_is_a_valid_scenario_within_its_ranges(seed):
    w = random_world(seed)
    assert w == random_world(seed)  # the same seed, the same world
    area = Polygon(w.survey.area)
    assert 0 <= len(w.targets) <= 3
    assert all(area.contains(Point(t.center)) for t in w.targets)
    assert all(math.dist(a.center, b.center) >= 40 for a in w.targets for b in w.targets
               if a is not b)
    for t in w.targets:
        height = t.size[2] if t.kind == "box" else t.height
        assert height >= 1.0
    assert w.survey.skip_lanes or w.survey.sonar_off  # something for the fill to do
    assert max(abs(s) for s in w.seabed.slope) <= 0.02
    assert len(w.seabed.hills) <= 3 and all(2 <= h.height <= 8 for h in w.seabed.hills)
    assert 0.03 <= w.seabed.roughness <= 0.12
    assert 0.02 <= w.multibeam.noise <= 0.1 and 90 <= w.multibeam.swath <= 130
    lanes = lane_pieces(w.survey.area, w.survey.lane_spacing, math.radians(w.survey.lane_heading))
    assert all(0 < k < len(lanes) - 1 for k in w.survey.skip_lanes)


def test_worlds_vary_and_some_hide_a_target_in_the_skipped_lane():
    worlds = [random_world(s) for s in range(60)]
    assert len({(w.seabed.depth, len(w.targets), tuple(w.survey.area[2])) for w in worlds}) == 60
    assert {len(w.targets) for w in worlds} == {0, 1, 2, 3}
    assert len({round(w.survey.lane_heading) for w in worlds}) > 30
    hidden = 0
    for w in worlds:
        if not w.survey.skip_lanes:
            continue
        lanes = lane_pieces(w.survey.area, w.survey.lane_spacing,
                            math.radians(w.survey.lane_heading))
        line = lanes[w.survey.skip_lanes[0]]
        for t in w.targets:
            if any(_near_segment(t.center, a, b) < 6 for a, b in line):
                hidden += 1
    assert hidden >= 5


def test_the_target_count_can_be_fixed():
    assert all(len(random_world(s, targets=0).targets) == 0 for s in range(10))
    assert all(len(random_world(s, targets=2).targets) == 2 for s in range(10))


def _near_segment(p, a, b) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    t = max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / (ax * ax + ay * ay)))
    return math.dist(p, (a[0] + t * ax, a[1] + t * ay))


def _drift_pct(w) -> float:
    """The drift a world's navigation makes over its survey, % of the distance: the
    consistent part k = hypot(scale, sin bias) of it, plus the random walk's RMS over the
    survey's duration at speed."""
    nav = w.navigation
    k = math.hypot(nav.velocity_scale_error, math.sin(math.radians(nav.heading_bias)))
    length = sum(leg.length_m for leg in survey_legs(w))
    duration = length / w.vehicle.speed
    return 100.0 * (k + nav.random_walk * math.sqrt(2.0 * duration) / length)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_an_ocean_world_is_the_same_world_in_a_real_ocean(seed):
    w = random_world(seed, ocean=True)
    assert w == random_world(seed, ocean=True)
    assert Scenario.model_validate(w.model_dump()) == w  # valid as written to a file
    calm = random_world(seed)
    # The seabed, targets and survey are the perfect-ocean world's, drawn as before.
    assert w.model_copy(update={"ocean": calm.ocean, "navigation": calm.navigation,
                                "multibeam": calm.multibeam}) == calm
    assert calm.ocean.still and calm.navigation.perfect and calm.multibeam.outliers == 0
    assert w.ocean.strongest_mps() <= 0.5 + 1e-9
    assert 0.1 - 1e-9 <= _drift_pct(w) <= 0.6 + 1e-9
    assert 0.0 <= w.multibeam.outliers <= 0.006
    assert abs(w.multibeam.sound_speed_error) <= 6.0
    assert w.multibeam.model_copy(update={"outliers": 0.0, "sound_speed_error": 0.0}) == \
        calm.multibeam


def test_ocean_draws_span_the_issues_ranges_and_a_bit_beyond():
    worlds = [random_world(s, ocean=True) for s in range(120)]
    strongest = [w.ocean.strongest_mps() for w in worlds]
    assert min(strongest) < 0.05 and max(strongest) > 0.45  # the issue's 0.4, and beyond
    quadrants = {(w.ocean.current[0] > 0, w.ocean.current[1] > 0) for w in worlds}
    assert len(quadrants) == 4  # any direction
    tides = [w.ocean.tide for w in worlds if w.ocean.tide is not None]
    assert 10 < len(tides) < 110 and max(t.amplitude for t in tides) > 0.2
    drift = [_drift_pct(w) for w in worlds]
    assert min(drift) < 0.15 and max(drift) > 0.55  # the issue's 0.1-0.5 %, and beyond
    # The consistent part's share of each world's drift.
    share = [100 * math.hypot(w.navigation.velocity_scale_error,
                              math.sin(math.radians(w.navigation.heading_bias))) / d
             for w, d in zip(worlds, drift, strict=True)]
    assert min(share) < 0.1 and max(share) > 0.9  # all random walk, or nearly all consistent
    scale = [w.navigation.velocity_scale_error for w in worlds]
    bias = [w.navigation.heading_bias for w in worlds]
    assert min(scale) < 0 < max(scale) and min(bias) < 0 < max(bias)
    outliers = [w.multibeam.outliers for w in worlds]
    assert min(outliers) < 0.0005 and max(outliers) > 0.0055  # up to the issue's 0.5 %
    c = [w.multibeam.sound_speed_error for w in worlds]
    assert min(c) < -5.0 and max(c) > 5.0  # either sign, beyond the issue's 5 m/s


def test_callers_bound_the_ocean():
    for s in range(30):
        w = random_world(s, ocean=True, max_current_mps=0.1, drift_pct=(0.2, 0.3),
                         max_outliers=0.001, max_sound_speed_error_mps=1.0)
        assert w.ocean.strongest_mps() <= 0.1 + 1e-9
        assert 0.2 - 1e-9 <= _drift_pct(w) <= 0.3 + 1e-9
        assert w.multibeam.outliers <= 0.001 and abs(w.multibeam.sound_speed_error) <= 1.0
