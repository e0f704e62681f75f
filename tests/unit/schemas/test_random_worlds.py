"""The random-world generator the mission claims are checked on: valid, reproducible, varied."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from tests.helpers.worlds import random_world


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_every_world_is_a_valid_scenario_with_targets_inside_and_a_gap(seed):
    w = random_world(seed)
    assert w == random_world(seed)  # the same seed, the same world
    area = Polygon(w.survey.area)
    assert 1 <= len(w.targets) <= 3
    assert all(area.contains(Point(t.center)) for t in w.targets)
    assert w.survey.skip_lanes or w.survey.sonar_off  # something for the fill to do


def test_worlds_differ_from_seed_to_seed():
    worlds = [random_world(s) for s in range(20)]
    assert len({(w.seabed.depth, len(w.targets), tuple(w.survey.area[2])) for w in worlds}) == 20
