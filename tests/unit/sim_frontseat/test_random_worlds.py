"""The random-world generator the claims are checked on: valid, reproducible, varied, and
within the ranges it promises."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from sim_frontseat.protocol.survey import lane_pieces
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
