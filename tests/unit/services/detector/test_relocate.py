"""Finding a target again from one line beside it, in a frame the navigation has moved."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given
from hypothesis import strategies as st

from services.detector.relocate import relocate
from sim_frontseat.passes import pings_along
from sim_frontseat.payload.multibeam import MultibeamSonar
from sim_frontseat.payload.world import World
from sim_frontseat.random_worlds import random_world
from tests.helpers.budget import examples

pytestmark = pytest.mark.unit


def _sighting(seed: int, shift: tuple[float, float], offset_m: float):
    """A seeded random world with one target; soundings of a line beside it, flown at 15 m
    above its top and placed `shift` off (a navigation that has drifted)."""
    world = random_world(seed, targets=1)
    target = world.targets[0]
    w = World(world)
    sonar = MultibeamSonar(world.multibeam, w, world.seed)
    c = np.array(target.center, dtype=float)
    top = float(w.depth_below(np.array([c[0]]), np.array([c[1]]))[0])
    depth = max(top - 15.0, 2.0)
    yaw = math.radians(getattr(target, "yaw", 0.0))
    u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-u[1], u[0]])
    a = c + 50.0 * u + offset_m * v
    b = c - 20.0 * u + offset_m * v
    pings = pings_along(sonar, (a[0], a[1], depth), (b[0], b[1], depth), 0.75)
    pts = np.concatenate(pings).astype(np.float64)
    pts[:, 0] += shift[0]
    pts[:, 1] += shift[1]
    size = (getattr(target, "size", None) or (2 * target.radius, 2 * target.radius,
                                                target.height))
    return world, target, pts, size


@examples(12, suppress=(HealthCheck.too_slow,))
@example(seed=490, dn=0.0, de=0.0, offset=5.3)  # a 17 m box seen 11 m long from one line
@given(seed=st.integers(0, 10_000), dn=st.floats(-6, 6), de=st.floats(-6, 6),
       offset=st.floats(-16, 16))
def test_a_target_seen_from_a_line_beside_it_is_found_where_the_shifted_frame_has_it(
        seed, dn, de, offset):
    world, target, pts, size = _sighting(seed, (dn, de), offset)
    ins = world.inspection
    # Looked for where the survey saw it (no shift known yet), as far as the shift could be.
    seen = relocate(pts, tuple(target.center), radius_m=10.0, size_m=size,
                    cell_m=ins.gap_cell, min_target_height_m=ins.min_target_height,
                    ping_spacing_m=0.75)
    assert seen.seen, seen.reason
    want = np.array([target.center[0] + dn, target.center[1] + de])
    yaw = math.radians(getattr(target, "yaw", 0.0))
    u, v = np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])
    off = np.asarray(seen.center_ne_m) - want
    # The box of a side view: across the object's axis, within a metre of it...
    assert abs(off @ v) < 1.0
    # ...and along it off by no more than half of what the box seen lacks of the object's
    # length (a long object whose top fills whole cells may be seen shorter from one line: the
    # handler then trusts only the across part).
    missing = max(max(size[0], size[1]) - seen.size_m[0], 0.0)
    assert abs(off @ u) < missing / 2 + 0.75


def test_a_target_not_there_is_not_seen_and_the_reason_says_what_was_looked_at():
    world, target, pts, size = _sighting(3, (0.0, 0.0), 10.0)
    ins = world.inspection
    far = (target.center[0] + 60.0, target.center[1] + 60.0)
    seen = relocate(pts, far, radius_m=5.0, size_m=size, cell_m=ins.gap_cell,
                    min_target_height_m=ins.min_target_height, ping_spacing_m=0.75)
    assert not seen.seen
    assert seen.reason
