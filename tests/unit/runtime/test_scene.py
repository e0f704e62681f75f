"""The scene drawn for Foxglove, from messages of our own: its geometry against the messages'
numbers, its frames against rotations done by hand. (Every message against Foxglove's own
published JSON Schemas: tests/integration/services/test_foxglove.py, as that fetches them.)"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.tools import scene as sc
from schemas.bathymetry import BathymetryModel
from schemas.foxglove import Quaternion, SceneUpdate
from schemas.frontseat import FrontseatEvent, FrontseatStatus, Mode
from schemas.geodesy import LocalFrame
from schemas.planning import FollowPath, PathProgress, Route
from tests.helpers.scene_messages import T0_NS, nav, report, survey, target

REPO = Path(__file__).resolve().parents[3]
finite = st.floats(-1e4, 1e4, allow_nan=False)


def rotate(q: Quaternion, v: np.ndarray) -> np.ndarray:
    """v turned by the unit quaternion q: q v q*, written out."""
    u = np.array([q.x, q.y, q.z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + q.w * v)


@given(n=finite, e=finite, d=finite)
def test_the_ned_frame_is_drawn_east_north_up(n, e, d):
    assert rotate(sc.NED_IN_MAP, np.array([n, e, d])) == pytest.approx([e, n, -d], abs=1e-6)


@given(heading=st.floats(0, 2 * math.pi))
def test_the_vehicle_points_along_its_heading(heading):
    out = dict(sc.Scene().feed(nav(1.0, 5.0, 6.0, 7.0, heading), T0_NS))
    pose = out[sc.POSE].pose
    forward = rotate(pose.orientation, np.array([1.0, 0.0, 0.0]))
    # Clockwise from north, seen from above: north cos, east sin, level.
    assert forward == pytest.approx([math.cos(heading), math.sin(heading), 0.0], abs=1e-9)
    assert (pose.position.x, pose.position.y, pose.position.z) == (5.0, 6.0, 7.0)


@settings(max_examples=50, deadline=None)
@given(n=st.floats(-3000, 3000), e=st.floats(-3000, 3000))
def test_the_location_fix_is_where_the_nav_says(n, e):
    s = sc.Scene()
    plan = survey()
    s.feed(plan, T0_NS)
    out = dict(s.feed(nav(1.0, n, e, 12.0), T0_NS))
    fix = out[sc.FIX]
    back = LocalFrame(*plan.origin_rad).to_local(math.radians(fix.latitude),
                                                 math.radians(fix.longitude))
    assert back == pytest.approx((n, e), abs=0.01)
    assert fix.altitude == -12.0


@given(heading=st.floats(0, 2 * math.pi, exclude_max=True), surge=st.floats(0, 3),
       rate=st.floats(-0.5, 0.5))
def test_the_fix_heads_and_moves_as_the_vehicle(heading, surge, rate):
    """Foxglove's LocationFix: heading in radians clockwise from north; velocity east,
    north, up."""
    s = sc.Scene()
    s.feed(survey(), T0_NS)
    n = nav(1.0, 10.0, 20.0, 5.0, heading).model_copy(
        update={"surge_mps": surge, "depth_rate_mps": rate})
    fix = dict(s.feed(n, T0_NS))[sc.FIX]
    assert fix.heading == pytest.approx(heading)
    v = fix.velocity
    assert (v.x, v.y, v.z) == pytest.approx((surge * math.sin(heading),
                                             surge * math.cos(heading), -rate))
    assert fix.frame_id == sc.VEHICLE


def test_without_a_geodetic_origin_there_is_no_fix():
    s = sc.Scene()
    s.feed(survey(origin=None), T0_NS)
    assert sc.FIX not in dict(s.feed(nav(1.0, 1.0, 2.0, 3.0), T0_NS))


@settings(max_examples=30, deadline=None)
@given(rows=st.integers(1, 12), cols=st.integers(1, 12), d0=st.floats(5, 100),
       gn=st.floats(-0.2, 0.2), ge=st.floats(-0.2, 0.2), cell=st.floats(1, 20))
def test_the_seabed_mesh_lies_on_the_planes(rows, cols, d0, gn, ge, cell):
    """One seabed plane in every cell: the mesh's corners lie on it, two triangles a cell,
    the shallowest corner drawn in the ramp's first colour."""
    origin = (-50.0, 20.0)
    cn = origin[0] + (np.arange(rows) + 0.5) * cell
    ce = origin[1] + (np.arange(cols) + 0.5) * cell
    planes = np.zeros((rows, cols, 3))
    planes[..., 0] = d0 + gn * cn[:, None] + ge * ce[None, :]
    planes[..., 1], planes[..., 2] = gn, ge
    bathy = BathymetryModel(t_s=1.0, origin_m=origin, cell_m=cell, planes=planes)
    mesh = sc.seabed_mesh(bathy)
    pts = np.array([[p.x, p.y, p.z] for p in mesh.points])
    assert len(pts) == (rows + 1) * (cols + 1)
    assert pts[:, 2] == pytest.approx(d0 + gn * pts[:, 0] + ge * pts[:, 1], abs=2e-3)
    assert len(mesh.indices) == 6 * rows * cols and max(mesh.indices) < len(pts)
    assert len(mesh.colors) == len(pts)
    top = int(np.argmin(pts[:, 2]))
    spread = float(np.ptp(pts[:, 2]))
    if spread > 1e-3:
        # The points are rounded to the millimetre, the colours made from the depths before:
        # the shallowest point drawn may be up to a millimetre deeper than the shallowest
        # depth, which moves its colour along the ramp by that fraction of the spread.
        ramp = sc.DEPTH_RAMP
        step = float(np.abs(np.diff(ramp, axis=0)).max()) * (len(ramp) - 1)
        assert [mesh.colors[top].r, mesh.colors[top].g, mesh.colors[top].b] == pytest.approx(
            ramp[0].tolist(), abs=1e-3 + step * 1e-3 / (spread - 1e-3))
    # Every triangle's corners are three distinct points of one cell.
    tri = np.asarray(mesh.indices).reshape(-1, 3)
    assert all(len(set(t)) == 3 for t in tri.tolist())


def test_targets_are_cubes_where_the_report_puts_them_and_old_ones_go():
    s = sc.Scene()
    s.feed(survey(), T0_NS)
    first = dict(s.feed(report(0, [target(0, 40, 50), target(1, 60, 20, yaw=2.0)]), T0_NS))
    upd = first[sc.DETECTION]
    assert upd.deletions[0].type == 1  # ALL: the report is the whole picture
    cubes = {e.id: e.cubes[0] for e in upd.entities if e.cubes}
    assert set(cubes) == {"target:0", "target:1"}
    c = cubes["target:1"]
    assert (c.pose.position.x, c.pose.position.y) == (60, 20)
    assert c.pose.position.z == pytest.approx(28.0 + 1.0)  # top at 28 m, 2 m tall
    long_axis = rotate(c.pose.orientation, np.array([1.0, 0.0, 0.0]))
    assert long_axis == pytest.approx([math.cos(2.0), math.sin(2.0), 0.0], abs=1e-9)
    assert (c.size.x, c.size.y, c.size.z) == (8.0, 4.0, 2.0)
    gaps = [e for e in upd.entities if e.id.startswith("gap:")]
    assert len(gaps) == 1 and len(gaps[0].lines[0].points) == 4
    assert all(p.z == 10.0 for p in gaps[0].lines[0].points)  # drawn at the survey depth
    # Target 1 merged into 0: the next report has one, and that is all a client keeps.
    second = dict(s.feed(report(1, [target(0, 41, 50)]), T0_NS + 1))[sc.DETECTION]
    assert {e.id for e in second.entities if e.cubes} == {"target:0"}
    assert s.current(sc.DETECTION) == [second]


def test_the_track_is_every_metre_flown_in_pieces_a_late_client_gets_whole():
    s = sc.Scene()
    path = [(k * 0.4, 0.05 * k, 10.0) for k in range(4000)]  # 1600 m at 0.4 m a fix
    for k, p in enumerate(path):
        s.feed(nav(0.1 * k, *p), T0_NS + k)
    [whole] = s.current(sc.TRACK)
    pieces = [e.lines[0].points for e in whole.entities]
    assert len(pieces) > 1 and all(len(p) <= sc.TRACK_SEGMENT for p in pieces)
    for a, b in itertools.pairwise(pieces):
        assert a[-1] == b[0]  # no hole where one piece ends and the next begins
    pts = [(p.x, p.y, p.z) for piece in pieces for p in piece]
    steps = [math.dist(a, b) for a, b in itertools.pairwise(pts) if a != b]
    assert min(steps) >= sc.TRACK_STEP_M - 1e-3 and max(steps) < sc.TRACK_STEP_M + 0.5
    assert math.dist(pts[-1], path[-1]) < sc.TRACK_STEP_M + 0.5


def apply(shown: dict[str, object], update: SceneUpdate) -> None:
    """What a Foxglove client keeps of a channel's entities after an update."""
    for d in update.deletions:
        if d.type == 1:
            shown.clear()
        else:
            shown.pop(d.id, None)
    for ent in update.entities:
        shown[ent.id] = ent


def test_a_client_watching_the_track_sees_what_a_late_one_gets():
    """Piece after piece, the track a client has drawn from the updates as they came has no
    hole where a piece filled, and its last metres come with the next status."""
    s = sc.Scene()
    live: dict[str, object] = {}
    for k in range(3000):
        for channel, msg in s.feed(nav(0.1 * k, 0.4 * k, 0.0, 10.0), T0_NS + k):
            if channel == sc.TRACK:
                apply(live, msg)
    for channel, msg in s.feed(FrontseatStatus(t_s=300.5, mode=Mode.SURFACE, mode_since_s=300.0,
                                               mission_timeout_s=7200), T0_NS):
        if channel == sc.TRACK:
            apply(live, msg)
    late: dict[str, object] = {}
    apply(late, s.current(sc.TRACK)[0])

    def points(shown):
        return {k: e.lines[0].points for k, e in shown.items()}

    assert len(late) >= 3 and points(live) == points(late)
    last = late[f"track:{len(late) - 1}"].lines[0].points[-1]
    assert last.x == pytest.approx(0.4 * 2999, abs=sc.TRACK_STEP_M)


def path(pid: str, kind: str = "transit", mode: str = "append") -> FollowPath:
    return FollowPath(t_s=1.0, path=Route(path_id=pid, points=np.array(
        [[0, 0, 10], [50, 0, 10]]), speed_mps=1.5), kind=kind, mode=mode)


def progress(pid: str | None, done: list[str]) -> PathProgress:
    return PathProgress(t_s=2.0, path_id=pid, along_m=1.0, length_m=50.0, cross_track_m=0.0,
                        queued=0, done=done)


def test_paths_show_which_is_flown_and_a_replacement_takes_the_rest_away():
    s = sc.Scene()
    shown: dict[str, object] = {}

    def feed(msg) -> None:
        for channel, m in s.feed(msg, T0_NS):
            if channel == sc.PATHS:
                apply(shown, m)

    def state(pid: str) -> str:
        return {kv.key: kv.value for kv in shown[f"path:{pid}"].metadata}["state"]

    feed(path("hold", "hold"))
    feed(path("a"))
    feed(path("b"))
    feed(progress("hold", []))
    assert [state(p) for p in ("hold", "a", "b")] == ["flying", "queued", "queued"]
    feed(progress("a", ["hold"]))
    assert [state(p) for p in ("hold", "a", "b")] == ["flown", "flying", "queued"]
    assert shown["path:hold"].lines[0].color.a < shown["path:a"].lines[0].color.a
    feed(path("c", "inspect", mode="replace"))  # the follower drops a and b for c
    assert set(shown) == {"path:hold", "path:c"}
    late: dict[str, object] = {}
    apply(late, s.current(sc.PATHS)[0])
    assert late == shown


def test_a_mode_too_short_for_the_status_still_shows_in_the_state_plot():
    s = sc.Scene()
    modes = []
    msgs = [FrontseatStatus(t_s=10.0, mode=Mode.BACKSEAT, mode_since_s=5.0,
                            mission_timeout_s=7200),
            FrontseatEvent(t_s=10.2, kind="setpoint_timeout", mode=Mode.LOITER,
                           previous_mode=Mode.BACKSEAT),
            FrontseatEvent(t_s=10.6, kind="control_granted", mode=Mode.BACKSEAT,
                           previous_mode=Mode.LOITER),
            FrontseatStatus(t_s=11.0, mode=Mode.BACKSEAT, mode_since_s=10.6,
                            mission_timeout_s=7200)]
    for m in msgs:
        modes += [p.mode for c, p in s.feed(m, T0_NS) if c == sc.STATE_PLOT]
    assert modes == ["BACKSEAT", "LOITER", "BACKSEAT"]


def test_a_late_client_gets_the_newest_of_each_channel():
    s = sc.Scene()
    s.feed(survey(), T0_NS)
    s.feed(nav(1.0, 1, 2, 3), T0_NS)
    s.feed(nav(2.0, 4, 5, 6), T0_NS + 1)
    s.feed(FollowPath(t_s=2.0, path=Route(path_id="a", points=np.array([[0, 0, 10], [1, 0, 10]]),
                                          speed_mps=1.5), kind="hold"), T0_NS)
    s.feed(FollowPath(t_s=3.0, path=Route(path_id="b", points=np.array([[1, 0, 10], [2, 0, 10]]),
                                          speed_mps=1.5), kind="inspect"), T0_NS)
    [pose] = s.current(sc.POSE)
    assert pose.pose.position.x == 4
    tf = s.current(sc.TF)
    assert {t.child_frame_id for t in tf} == {"ned", "vehicle"}
    [paths] = s.current(sc.PATHS)
    assert [e.id for e in paths.entities] == ["path:a", "path:b"]
    assert s.current(sc.SURVEY) and s.current(sc.MARKER)


def test_the_layout_shows_only_channels_the_bridge_serves():
    layout = json.loads((REPO / "docs" / "foxglove-layout.json").read_text())

    def panels(node) -> list[str]:
        return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])

    shown = panels(layout["layout"])
    assert sorted(shown) == sorted(layout["configById"])  # every panel placed, once
    kinds = {p.split("!")[0] for p in shown}
    assert {"3D", "map", "Plot", "RosOut"} <= kinds

    def topics(node, key=""):
        if key == "publish":  # what the 3D panel would publish when clicked: nothing here
            return set()
        if isinstance(node, dict):
            return set().union(*(topics(v, k) for k, v in node.items()), set(
                k for k in node if k.startswith("/")))
        if isinstance(node, list):
            return set().union(*(topics(v) for v in node))
        if isinstance(node, str) and node.startswith("/"):
            return {node.split(".")[0].split("{")[0]}
        return set()

    used = topics(layout["configById"])
    assert used and used <= set(sc.CHANNELS), used - set(sc.CHANNELS)
