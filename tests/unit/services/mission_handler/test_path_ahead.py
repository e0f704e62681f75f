"""The path kept ahead of the vehicle (path_ahead.py), on its own: the tail, how long the path
ahead lasts, the holds that keep it long enough, cut short, or extended by a circle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from schemas.mission import MissionCheckpoint, MissionSpec, SubareaState
from schemas.planning import PathProgress, Pose, Route
from schemas.scenario import VehicleSpec
from services.mission_handler.actions import Ids, Now, Outbox, SendPath
from services.mission_handler.follower_watch import FollowerWatch
from services.mission_handler.path_ahead import PathAhead
from services.mission_handler.subareas import densify
from tests.unit.services.mission_handler.test_mission_core import SPEC, Quiet, nav

SLACK_S = 20.0  # how much longer than needed a hold may run before it is cut


def parts(speed: float = SPEC.vehicle.speed) -> tuple[PathAhead, FollowerWatch, Outbox]:
    spec = MissionSpec(vehicle=VehicleSpec(speed=speed))
    state = MissionCheckpoint()
    out = Outbox(state)
    follower = FollowerWatch(Quiet())
    return PathAhead(spec, follower, Ids(state), out, Quiet()), follower, out


def at(t: float = 100.0, wall: float = 0.0, compute_speed: float = 1.0) -> Now:
    return Now(t_s=t, wall_s=wall, compute_speed=compute_speed)


def sent(out: Outbox) -> list:
    return [a.message for a in out.take() if isinstance(a, SendPath)]


def on(follower: FollowerWatch, path_id: str | None, along: float = 0.0,
       done: list[str] | None = None) -> None:
    follower.on_progress(PathProgress(t_s=100.0, path_id=path_id, along_m=along,
                                      length_m=0.0, cross_track_m=0.0, queued=0,
                                      done=done or []))


def route(path_id: str, *points) -> Route:
    return Route(path_id=path_id, points=np.array(points, float), speed_mps=1.5)


def straight(path_id: str, length: float) -> Route:
    return Route(path_id=path_id, points=densify((0.0, 0.0, 10.0), (length, 0.0, 10.0)),
                 speed_mps=1.5)


def heading_of(points: np.ndarray, k: int = -1) -> float:
    a, b = (points[k - 1], points[k]) if k < 0 else (points[k], points[k + 1])
    return math.atan2(b[1] - a[1], b[0] - a[0]) % (2 * math.pi)


def angle_diff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


TAIL = Pose(north_m=10.0, east_m=-5.0, depth_m=12.0, heading_rad=0.7)

# -- the tail ------------------------------------------------------------------------------


@settings(max_examples=30)
@given(pts=st.lists(st.tuples(st.floats(-500, 500), st.floats(-500, 500), st.floats(0, 100)),
                    min_size=2, max_size=4).filter(
                        lambda p: math.dist(p[-1][:2], p[-2][:2]) > 1e-3))
def test_the_tail_is_the_end_of_the_last_path_heading_along_its_last_segment(pts):
    ahead, _, out = parts()
    ahead.send(straight("first/line/1", 30.0), "inspect", None, at())
    ahead.send(route("x/transit/2", *pts), "transit", None, at(t=101.0, wall=7.0))
    t = ahead.tail
    assert (t.north_m, t.east_m, t.depth_m) == pytest.approx(pts[-1])
    (n0, e0, _), (n1, e1, _) = pts[-2], pts[-1]
    assert angle_diff(t.heading_rad, math.atan2(e1 - e0, n1 - n0)) < 1e-9
    # `% 2 pi` of a tiny negative angle is 2 pi itself: the same heading as 0
    assert 0.0 <= t.heading_rad <= 2 * math.pi
    assert ahead.sent_ids() == ["first/line/1", "x/transit/2"]
    assert (ahead.sent_t_s, ahead.sent_wall_s) == (101.0, 7.0)
    assert [m.mode for m in sent(out)] == ["append", "append"]


def test_a_replacement_forgets_what_was_sent_before():
    ahead, _, out = parts()
    ahead.send(straight("a/line/1", 30.0), "inspect", None, at())
    ahead.send(straight("b/line/2", 30.0), "hold", None, at(), mode="replace")
    assert ahead.sent_ids() == ["b/line/2"]
    assert [m.mode for m in sent(out)] == ["append", "replace"]


def test_a_path_sent_for_a_subarea_carries_its_label_and_reference():
    ahead, _, out = parts()
    s = SubareaState(label="fill:3", kind="fill", ref_id=3, lines=[])
    ahead.send(straight("fill:3/line/1", 30.0), "fill", s, at(), planning_s=0.25)
    (m,) = sent(out)
    assert (m.label, m.ref_id, m.kind, m.planning_s) == ("fill:3", 3, "fill", 0.25)
    ahead.send(straight("hold/line/2", 30.0), "hold", None, at())
    (m,) = sent(out)
    assert (m.label, m.ref_id) == ("hold", None)


# -- how long the path ahead lasts -----------------------------------------------------------


@settings(max_examples=30)
@given(speed=st.floats(0.5, 3.0), lengths=st.lists(st.floats(2.0, 500.0), min_size=1,
                                                    max_size=5),
       where=st.integers(-1, 4), along=st.floats(0.0, 1.0), done=st.integers(0, 5))
def test_ahead_counts_from_the_follower_on_its_path_else_the_unfinished_paths(
        speed, lengths, where, along, done):
    ahead, follower, _ = parts(speed)
    ids = [f"p/line/{k}" for k in range(len(lengths))]
    for i, length in zip(ids, lengths, strict=True):
        ahead.send(straight(i, length), "inspect", None, at())
    metres = [ahead.sent[k].length_m for k in range(len(ids))]
    finished = ids[:done]
    if 0 <= where < len(ids):
        on(follower, ids[where], along * metres[where], finished)
        want = metres[where] * (1 - along) + sum(metres[where + 1:])
    else:  # idle, or on a path not ours
        on(follower, None if where < 0 else "other/line/9", 3.0, finished)
        want = sum(m for i, m in zip(ids, metres, strict=True) if i not in finished)
    assert ahead.ahead_s() == pytest.approx(want / speed)


def test_nothing_sent_is_nothing_ahead():
    ahead, _, _ = parts()
    assert ahead.ahead_s() == 0.0


# -- holds ----------------------------------------------------------------------------------


@settings(max_examples=30)
@given(mission_s=st.floats(0.0, 300.0), speed=st.floats(0.5, 3.0),
       heading=st.floats(0.0, 2 * math.pi, exclude_max=True))
def test_a_hold_runs_straight_on_from_the_tail_at_its_depth_twenty_metres_at_least(
        mission_s, speed, heading):
    ahead, _, out = parts(speed)
    tail = TAIL.model_copy(update={"heading_rad": heading})
    ahead.tail = tail
    ahead.hold(mission_s, at())
    (m,) = sent(out)
    pts = m.path.points
    assert m.kind == "hold" and m.mode == "append" and m.label == "hold"
    assert np.allclose(pts[0], (tail.north_m, tail.east_m, tail.depth_m))
    assert np.allclose(pts[:, 2], tail.depth_m)
    assert m.path.length_m == pytest.approx(max(speed * mission_s, 20.0), rel=1e-9)
    assert m.path.length_m >= 20.0 - 1e-9
    assert angle_diff(heading_of(pts, 0), heading) < 1e-6
    # and straight: every point on the line from the tail
    d = pts[:, :2] - pts[0, :2]
    assert np.allclose(d[:, 0] * math.sin(heading) - d[:, 1] * math.cos(heading), 0.0,
                       atol=1e-6)
    assert np.diff(np.linalg.norm(d, axis=1)).max() <= 2.0 + 1e-9  # points 2 m apart at most
    # the tail moves to its end, heading the same way
    assert (ahead.tail.north_m, ahead.tail.east_m) == pytest.approx(tuple(pts[-1, :2]))
    assert angle_diff(ahead.tail.heading_rad, heading) < 1e-6


def test_restart_from_replaces_everything_with_a_hold_from_the_vehicle():
    ahead, _, out = parts()
    ahead.send(straight("a/line/1", 30.0), "inspect", None, at())
    ahead.restart_from(nav(n=3.0, e=4.0, depth=17.0, heading=1.2), 10.0, at())
    m = sent(out)[-1]
    assert m.mode == "replace" and ahead.sent_ids() == [m.path.path_id]
    assert np.allclose(m.path.points[0], (3.0, 4.0, 17.0))
    assert angle_diff(heading_of(m.path.points, 0), 1.2) < 1e-6


# -- keeping enough ahead --------------------------------------------------------------------


@settings(max_examples=30)
@given(speed=st.floats(1.0, 3.0), first_s=st.floats(1.0, 400.0), along=st.floats(0.0, 1.0),
       need=st.floats(3.0, 300.0))
@example(speed=1.5, first_s=85.0, along=0.0, need=60.0)  # 25 s over: cut
@example(speed=1.5, first_s=75.0, along=0.0, need=60.0)  # 15 s over: kept
@example(speed=1.5, first_s=100.0, along=0.5, need=60.0)  # 50 s ahead: lengthened
def test_after_keep_ahead_the_path_ahead_lasts_what_is_needed_and_not_far_more(
        speed, first_s, along, need):
    """On a hold of any length, anywhere along it: afterwards the path ahead lasts at least
    `need`; a hold that ran on far longer is cut to about `need` plus at most the slack,
    starting just behind the vehicle, along the hold it was on."""
    ahead, follower, out = parts(speed)
    ahead.tail = TAIL
    ahead.hold(first_s, at())
    (first,) = sent(out)
    on(follower, first.path.path_id, along * first.path.length_m)
    before = ahead.ahead_s()
    ahead.keep_ahead(need, at())
    after = sent(out)
    assert ahead.ahead_s() >= need - 1e-6
    if before < need:
        (more,) = after
        assert more.mode == "append" and more.kind == "hold"
        assert np.allclose(more.path.points[0], first.path.points[-1])
    elif before > need + SLACK_S:
        (cut,) = after
        assert cut.mode == "replace" and cut.kind == "hold"
        assert ahead.ahead_s() <= need + SLACK_S
        pts, old = cut.path.points, first.path.points
        # on the old line, from behind the vehicle to past where it will be in `need`
        start = np.linalg.norm(pts[0, :2] - old[0, :2])
        assert start <= along * first.path.length_m + 1e-6
        assert start >= along * first.path.length_m - 4.0 - 1e-6
        assert any(np.allclose(pts[0], q) for q in old)
        assert angle_diff(heading_of(pts, 0), TAIL.heading_rad) < 1e-6
    else:
        assert after == []  # long enough, and not too long


def test_a_long_path_that_is_not_a_hold_is_never_cut():
    ahead, follower, out = parts()
    ahead.send(straight("inspect:0/line/1", 600.0), "inspect", None, at())
    on(follower, "inspect:0/line/1", 1.0)
    sent(out)
    ahead.keep_ahead(10.0, at())
    assert sent(out) == []


def test_a_long_hold_the_follower_is_not_on_yet_is_not_cut():
    ahead, follower, out = parts()
    ahead.send(straight("inspect:0/line/1", 30.0), "inspect", None, at())
    ahead.tail = TAIL
    ahead.hold(400.0, at())
    on(follower, "inspect:0/line/1", 1.0)
    sent(out)
    ahead.keep_ahead(10.0, at())
    assert sent(out) == []


def test_without_a_tail_nothing_is_kept_or_extended():
    ahead, _, out = parts()
    ahead.keep_ahead(100.0, at())
    ahead.extend(100.0, 1.0, at())
    assert sent(out) == [] and ahead.tail is None


# -- a circle while a query is late ---------------------------------------------------------


@settings(max_examples=30)
@given(waited=st.floats(0.0, 20.0), expected=st.floats(0.1, 10.0),
       compute_speed=st.floats(0.5, 50.0), ahead_m=st.floats(2.0, 2000.0))
@example(waited=1.7, expected=2.0, compute_speed=1.0, ahead_m=10.0)  # not late yet
@example(waited=1.8, expected=2.0, compute_speed=1.0, ahead_m=10.0)  # late, and short
@example(waited=5.0, expected=2.0, compute_speed=10.0, ahead_m=44.0)  # 29.3 s < 30 s
@example(waited=5.0, expected=2.0, compute_speed=10.0, ahead_m=46.0)  # 30.7 s: enough
def test_a_circle_is_added_only_when_the_query_is_late_and_the_path_ahead_short(
        waited, expected, compute_speed, ahead_m):
    ahead, _, out = parts()
    ahead.send(straight("inspect:0/line/1", ahead_m), "inspect", None, at())
    sent(out)
    before = ahead.ahead_s()
    ahead.extend(waited, expected, at(compute_speed=compute_speed))
    late = waited >= 0.9 * expected
    short = before < expected * compute_speed + 10.0
    circles = sent(out)
    assert bool(circles) == (late and short)
    if circles:
        assert ahead.ahead_s() > before


@settings(max_examples=30)
@given(heading=st.floats(0.0, 2 * math.pi, exclude_max=True),
       turn=st.floats(2.0, 40.0))
def test_the_circle_starts_and_ends_at_the_tail_and_leaves_the_tail_as_it_was(heading, turn):
    spec = MissionSpec(vehicle=VehicleSpec(min_turn_radius=turn))
    state = MissionCheckpoint()
    out = Outbox(state)
    ahead = PathAhead(spec, FollowerWatch(Quiet()), Ids(state), out, Quiet())
    tail = TAIL.model_copy(update={"heading_rad": heading})
    ahead.tail = tail
    ahead.hold(1.0, at())
    tail = ahead.tail
    sent(out)
    ahead.extend(50.0, 10.0, at())  # late, and 20 m is not enough for 10 s more
    (circle,) = sent(out)
    assert circle.kind == "hold" and circle.mode == "append"
    pts = circle.path.points
    here = (tail.north_m, tail.east_m, tail.depth_m)
    assert np.allclose(pts[0], here) and np.allclose(pts[-1], here)
    assert np.allclose(pts[:, 2], tail.depth_m)
    assert ahead.tail == tail
    # it leaves and comes back heading as the tail heads, and turns no tighter than it may
    assert angle_diff(heading_of(pts, 0), heading) < 0.2
    assert angle_diff(heading_of(pts, -1), heading) < 0.2
    centre = pts[:-1, :2].mean(axis=0)
    assert np.linalg.norm(pts[:, :2] - centre, axis=1).min() >= turn
    assert np.diff(pts, axis=0).any(axis=1).all()  # no two points the same


# -- the first hold ------------------------------------------------------------------------


def test_the_first_hold_prefers_the_handover_pose():
    ahead, _, out = parts()
    assert ahead.first_hold(TAIL, nav(n=99.0, e=99.0, heading=3.0), 30.0, 40.0, at())
    (m,) = sent(out)
    assert m.mode == "replace" and m.kind == "hold"
    assert np.allclose(m.path.points[0], (TAIL.north_m, TAIL.east_m, TAIL.depth_m))
    assert angle_diff(heading_of(m.path.points, 0), TAIL.heading_rad) < 1e-6
    assert m.path.length_m == pytest.approx(40.0 * SPEC.vehicle.speed)


def test_the_first_hold_falls_back_to_the_navigation_at_the_depth_given():
    ahead, _, out = parts()
    assert ahead.first_hold(None, nav(n=1.0, e=2.0, depth=3.0, heading=0.4), 30.0, 10.0, at())
    (m,) = sent(out)
    assert np.allclose(m.path.points[0], (1.0, 2.0, 30.0))  # the depth given, not the nav's
    assert angle_diff(heading_of(m.path.points, 0), 0.4) < 1e-6


def test_the_first_hold_waits_with_neither():
    ahead, _, out = parts()
    assert not ahead.first_hold(None, None, 30.0, 10.0, at())
    assert sent(out) == [] and ahead.tail is None
