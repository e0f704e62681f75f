"""Message and file models: round trips, versions, arrays, the topic table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from pydantic import ValidationError

from runtime.codec import encode
from schemas.arrays import Array
from schemas.base import Message
from schemas.bathymetry import BathymetryModel
from schemas.multibeam import MultibeamPing
from schemas.nav import NavState
from schemas.planning import Route, VehicleLimits
from schemas.timeline import Timeline
from schemas.topics import QUERIES, TOPICS, message_types
from tests.helpers.examples import EXAMPLES, example

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def test_every_bus_message_type_has_an_example():
    assert set(message_types()) <= set(EXAMPLES)


@pytest.mark.parametrize("msg_type", message_types(), ids=lambda t: t.__name__)
def test_json_round_trip_is_exact(msg_type: type[Message]):
    msg = example(msg_type)
    back = msg_type.model_validate_json(encode(msg))
    assert encode(back) == encode(msg)
    assert json.loads(encode(msg))["schema_version"] == 1


@given(t=st.floats(0, 1e7), n=finite, e=finite, d=st.floats(-10, 1e4), h=finite)
def test_nav_round_trips_any_finite_values(t, n, e, d, h):
    msg = NavState(t_s=t, north_m=n, east_m=e, depth_m=d, heading_rad=h, surge_mps=1.0,
                   depth_rate_mps=0.0)
    assert NavState.model_validate_json(encode(msg)) == msg


def test_unknown_schema_version_is_refused_as_such():
    raw = json.loads(encode(example(NavState)))
    raw["schema_version"] = 2
    with pytest.raises(ValidationError) as err:
        NavState.model_validate(raw)
    assert err.value.errors()[0]["loc"] == ("schema_version",)


def test_non_finite_numbers_and_unknown_fields_are_refused():
    raw = json.loads(encode(example(NavState)))
    with pytest.raises(ValidationError):
        NavState.model_validate({**raw, "depth_m": float("nan")})
    with pytest.raises(ValidationError):
        NavState.model_validate({**raw, "depth_m": float("inf")})
    with pytest.raises(ValidationError) as err:
        NavState.model_validate({**raw, "colour": "red"})
    assert err.value.errors()[0]["type"] == "extra_forbidden"


@settings(max_examples=60)
@given(
    arr=hnp.arrays(
        dtype=np.float32,
        shape=st.tuples(st.integers(0, 300), st.just(3)),
        elements=st.floats(-1e6, 1e6, width=32),
    )
)
def test_soundings_travel_as_compact_binary(arr):
    ping = MultibeamPing(t_s=1, seq=1, north_m=0, east_m=0, depth_m=10, heading_rad=0,
                         beams=256, soundings=arr)
    wire = encode(ping)
    back = MultibeamPing.model_validate_json(wire)
    assert back.soundings.dtype == np.float32
    assert np.array_equal(back.soundings, arr)
    # base64 of float32: about 5.4 bytes per number, where JSON floats take 10 or more
    assert len(wire) < 400 + 5.5 * arr.size
    assert "data" in json.loads(wire)["soundings"]


def test_arrays_refuse_bad_shapes_nan_and_lying_lengths():
    good = np.zeros((4, 3), dtype="<f4")
    mk = lambda s: MultibeamPing(t_s=1, seq=1, north_m=0, east_m=0, depth_m=10,  # noqa: E731
                                 heading_rad=0, beams=4, soundings=s)
    with pytest.raises(ValidationError, match="shape"):
        mk(np.zeros((4, 2)))
    with pytest.raises(ValidationError, match="NaN"):
        mk(np.full((4, 3), np.nan))
    wire = json.loads(encode(mk(good)))
    wire["soundings"]["shape"] = [5, 3]  # claims more than the bytes hold
    with pytest.raises(ValidationError, match="bytes"):
        MultibeamPing.model_validate(wire)
    wire["soundings"] = [[1, 2, 3], [4, 5, 6]]  # plain lists are accepted from other clients
    assert MultibeamPing.model_validate(wire).soundings.shape == (2, 3)


@given(st.lists(st.lists(finite, min_size=3, max_size=3), min_size=2, max_size=50))
def test_array_fields_accept_lists_and_keep_values(rows):
    class Holder(Message):
        a: Array("<f8", None, 3)  # type: ignore[valid-type]

    h = Holder(a=rows)
    assert np.array_equal(Holder.model_validate_json(encode(h)).a, np.asarray(rows))


@settings(max_examples=50)
@given(
    d0=st.floats(5, 200), sn=st.floats(-0.2, 0.2), se=st.floats(-0.2, 0.2),
    cell=st.floats(1, 20), rows=st.integers(1, 12), cols=st.integers(1, 12),
    pts=st.lists(st.tuples(st.floats(-300, 300), st.floats(-300, 300)), min_size=1,
                 max_size=20),
)
def test_bathymetry_of_one_plane_gives_that_plane_everywhere(d0, sn, se, cell, rows, cols, pts):
    origin = (-50.0, -30.0)
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    cn = origin[0] + (i + 0.5) * cell
    ce = origin[1] + (j + 0.5) * cell
    planes = np.stack([d0 + sn * cn + se * ce, np.full_like(cn, sn), np.full_like(cn, se)], -1)
    model = BathymetryModel(t_s=0, origin_m=origin, cell_m=cell, planes=planes)
    n, e = np.asarray(pts).T
    assert np.allclose(model.depth_at(n, e), d0 + sn * n + se * e)
    assert np.allclose(model.slope_at(n, e), [sn, se])
    assert np.ndim(model.depth_at(1.0, 2.0)) == 0


def test_path_length_and_limits_consistency():
    p = Route(path_id="a", points=[[0, 0, 10], [3, 4, 10], [3, 4, 22]], speed_mps=1.5)
    assert p.length_m == pytest.approx(17.0)
    with pytest.raises(ValidationError):
        Route(path_id="a", points=[[0, 0, 10]], speed_mps=1.5)
    with pytest.raises(ValidationError, match="below speed"):
        VehicleLimits(speed_mps=0.2, min_turn_radius_m=5, max_vertical_speed_mps=0.3,
                      min_altitude_m=1, max_depth_m=10)


def test_topic_table_is_consistent():
    keys = [t.pattern for t in [*TOPICS.values(), *QUERIES.values()]]
    assert len(keys) == len(set(keys))
    for t in [*TOPICS.values(), *QUERIES.values()]:
        assert t.pattern.startswith("auv/{vehicle}/")
        assert "*" not in t.key("v1", **{p: "x" for p in t.parts})
    for t in TOPICS.values():
        assert issubclass(t.type, Message)
        assert t.capacity >= 1
    assert TOPICS["health"].wildcard("v1") == "auv/v1/health/*"
    assert TOPICS["health"].key("v1", service="planner") == "auv/v1/health/planner"
    # A stale setpoint must never be replayed to a frontseat that joins late.
    assert TOPICS["setpoint"].retained == 0


def test_timeline_must_start_with_dive_and_run_forward():
    ok = [{"t": 0, "mode": "DIVE", "reason": "start"}, {"t": 5, "mode": "SURVEY", "reason": "x"}]
    assert len(Timeline.model_validate(ok).root) == 2
    with pytest.raises(ValidationError, match="DIVE"):
        Timeline.model_validate(ok[1:])
    with pytest.raises(ValidationError, match="order"):
        Timeline.model_validate([ok[0], {"t": 9, "mode": "SURVEY", "reason": ""},
                                 {"t": 3, "mode": "HANDOVER", "reason": ""}])


@given(length=st.floats(5, 500), width=st.floats(0.5, 200), angle=st.floats(0, math.pi),
       n=st.floats(-1e3, 1e3), e=st.floats(-1e3, 1e3))
def test_the_narrowest_direction_of_a_rectangle_runs_along_its_longer_side(length, width,
                                                                           angle, n, e):
    from schemas.geometry import convex_hull, narrowest_direction

    c, s = math.cos(angle), math.sin(angle)
    u, v = np.array([c, s]), np.array([-s, c])
    rng = np.random.default_rng(1)
    local = rng.uniform(-0.5, 0.5, (200, 2)) * [length, width]
    corners = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * [length, width]
    pts = np.vstack([local, corners]) @ np.array([u, v]) + [n, e]
    hull = convex_hull(pts)
    assert len(hull) == 4 and shapely.LinearRing(hull).is_ccw
    assert shapely.Polygon(hull).area == pytest.approx(length * width, rel=1e-6)
    d, w = narrowest_direction(pts)
    assert w == pytest.approx(min(length, width), rel=1e-6)
    if abs(length - width) > 1e-6 * length:  # a square has two answers
        along = u if length > width else v
        assert abs(abs(d @ along) - 1.0) < 1e-6
