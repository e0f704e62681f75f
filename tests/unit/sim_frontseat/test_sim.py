"""The simulated vehicle, world, multibeam and survey, with no bus."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.frontseat import Mode
from schemas.geometry import contains, sample_inside
from schemas.nav import Setpoint
from schemas.scenario import Scenario, VehicleSpec
from sim_frontseat.payload.multibeam import MultibeamSonar
from sim_frontseat.payload.world import World
from sim_frontseat.protocol.envelope import Command
from sim_frontseat.protocol.modes import ControlRequest
from sim_frontseat.protocol.survey import lane_pieces, survey_legs, survey_plan
from sim_frontseat.simulation import Simulation
from sim_frontseat.vehicle import Vehicle, VehicleState


def scenario(**overrides) -> Scenario:
    base = {"seabed": {"depth": 40.0, "roughness": 0.0},
            "multibeam": {"noise": 0.0}}
    for k, v in overrides.items():
        base[k] = {**base.get(k, {}), **v} if isinstance(v, dict) else v
    return Scenario.model_validate(base)


@settings(max_examples=40, deadline=None)
@given(altitude=st.floats(5, 60), swath=st.floats(30, 150), beams=st.integers(16, 512),
       heading=st.floats(0, 2 * math.pi))
def test_swath_width_on_a_flat_seabed(altitude, swath, beams, heading):
    sc = scenario(multibeam={"swath": swath, "beams": beams, "max_range": 500.0})
    mb = MultibeamSonar(sc.multibeam, World(sc), seed=1)
    depth = 40.0 - altitude
    pts = mb.ping(0.0, 0.0, depth, heading)
    across = -pts[:, 0] * math.sin(heading) + pts[:, 1] * math.cos(heading)
    half = math.radians(swath) / 2
    expected = 2 * altitude * math.tan(half)
    # the outermost beams are the widest apart: one beam spacing at the edge
    spacing = altitude * (math.tan(half) - math.tan(half - math.radians(swath) / (beams - 1)))
    assert len(pts) == beams
    assert across.max() - across.min() == pytest.approx(expected, abs=spacing)
    assert np.allclose(pts[:, 2], 40.0, atol=1e-3)


def test_max_range_cuts_the_outer_beams():
    sc = scenario(multibeam={"swath": 150, "max_range": 60.0})
    pts = MultibeamSonar(sc.multibeam, World(sc), seed=1).ping(0, 0, 10.0, 0.0)
    r = np.linalg.norm(pts - [0, 0, 10.0], axis=1)
    assert r.max() <= 60.0 and len(pts) < 256
    assert np.abs(pts[:, 1]).max() == pytest.approx(math.sqrt(60**2 - 30**2), abs=1.0)


@settings(max_examples=30, deadline=None)
@given(yaw=st.floats(0, 180), height=st.floats(0.5, 6), length=st.floats(4, 20),
       width=st.floats(2, 10))
def test_rays_hit_a_box_top(yaw, height, length, width):
    sc = scenario(targets=[{"kind": "box", "center": [0, 0], "size": [length, width, height],
                            "yaw": yaw}])
    world = World(sc)
    mb = MultibeamSonar(sc.multibeam, world, seed=1)
    pts = mb.ping(0.0, 0.0, 10.0, 0.0)
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    along = pts[:, 0] * c + pts[:, 1] * s
    across = -pts[:, 0] * s + pts[:, 1] * c
    inside = (np.abs(along) < length / 2 - 0.05) & (np.abs(across) < width / 2 - 0.05)
    assert inside.any()
    assert np.allclose(pts[inside, 2], 40.0 - height, atol=1e-6)
    far = np.hypot(pts[:, 0], pts[:, 1]) > math.hypot(length, width)
    assert np.allclose(pts[far, 2], 40.0, atol=1e-3)
    assert float(world.depth_below(0.0, 0.0)) == pytest.approx(40.0 - height)


@settings(max_examples=40, deadline=None)
@given(yaw=st.sampled_from([0.0, 90.0, 180.0]), heading=st.sampled_from([0.0, 90.0, 180.0, 270.0]),
       away=st.floats(8.0, 200.0), side=st.sampled_from([-1.0, 1.0]))
def test_a_fan_beside_a_box_squarely_aligned_with_it_sees_only_seabed(yaw, heading, away, side):
    # Beams exactly parallel to a box face: the slab test's corner case.
    sc = scenario(targets=[{"kind": "box", "center": [0, 0], "size": [10.0, 6.0, 3.0],
                            "yaw": yaw}])
    world = World(sc)
    h = math.radians(heading)
    # `away` metres along the heading from the box's centre: the fan's plane misses the box.
    n, e = side * away * math.cos(h), side * away * math.sin(h)
    pts = MultibeamSonar(sc.multibeam, world, seed=1).ping(n, e, 10.0, h)
    assert len(pts) > 0
    assert np.allclose(pts[:, 2], 40.0, atol=1e-3)  # the seabed; never the box's top at 37


def test_rays_hit_a_cylinder_and_the_rough_seabed_is_seeded():
    sc = scenario(seabed={"roughness": 0.1},
                  targets=[{"kind": "cylinder", "center": [0, 0], "radius": 2, "height": 3}])
    world = World(sc)
    pts = MultibeamSonar(sc.multibeam, world, seed=1).ping(0.0, 0.0, 10.0, 0.0)
    on_top = np.hypot(pts[:, 0], pts[:, 1]) < 1.9
    assert on_top.any()
    base = float(world.seabed_depth(0.0, 0.0))
    assert np.allclose(pts[on_top, 2], base - 3.0, atol=1e-6)
    grid = np.linspace(-100, 100, 50)
    rough = world.roughness(*np.meshgrid(grid, grid))
    assert rough.std() == pytest.approx(0.1, rel=0.2)
    assert np.array_equal(World(sc).roughness(grid, grid), world.roughness(grid, grid))


@settings(max_examples=40, deadline=None)
@given(roughness=st.floats(0.0, 0.3), hill=st.floats(0.0, 15.0), depth=st.floats(1.0, 30.0),
       north=st.floats(-150, 150), east=st.floats(-150, 150),
       heading=st.floats(0, 2 * math.pi), seed=st.integers(0, 10_000))
def test_each_beam_returns_its_first_touch_of_a_rough_hilly_seabed(
        roughness, hill, depth, north, east, heading, seed):
    sc = scenario(seed=seed, seabed={"roughness": roughness, "slope": [0.02, -0.01],
                                     "hills": [{"center": [30, -20], "height": hill,
                                                "sigma": 25}]},
                  multibeam={"max_range": 150.0})
    world = World(sc)
    mb = MultibeamSonar(sc.multibeam, world, seed=1)
    origin = np.array([north, east, depth])
    d = mb.directions(heading)
    r = world.cast(origin, d, sc.multibeam.max_range)
    hit = np.isfinite(r)
    assert hit.sum() >= len(d) // 2  # the fan looks down: most beams reach 150 m of seabed
    pts = origin + r[hit, None] * d[hit]
    # On the seabed to a millimetre,
    assert np.abs(world.seabed_depth(pts[:, 0], pts[:, 1]) - pts[:, 2]).max() < 1e-3
    # and the water column above each return is water all the way (the first touch).
    along = np.linspace(0.0, 1.0, 400)[None, :, None] * (r[hit, None, None] - 0.01)
    before = origin + along * d[hit, None, :]
    assert (world.seabed_depth(before[..., 0], before[..., 1]) > before[..., 2]).all()


@settings(max_examples=60, deadline=None)
@given(
    commands=st.lists(
        st.tuples(st.floats(-10, 10), st.floats(-20, 200), st.floats(-2, 5)),
        min_size=1, max_size=8),
    spec=st.builds(VehicleSpec, speed=st.floats(0.5, 3), min_turn_radius=st.floats(3, 40),
                   max_vertical_speed=st.floats(0.05, 0.4), min_altitude=st.just(2.0),
                   max_depth=st.just(100.0)),
)
def test_the_vehicle_never_exceeds_its_turn_or_climb_limits(commands, spec):
    v = Vehicle(spec, VehicleState(0.0, 0.0, 10.0, 0.0, surge_mps=spec.speed))
    track = [v.state]
    for heading, depth, surge in commands:
        for _ in range(150):
            track.append(v.step(Command(heading, depth, surge), 0.1))
    for a, b in itertools.pairwise(track):
        assert abs(b.depth_rate_mps) <= spec.max_vertical_speed + 1e-12
        assert abs(b.depth_m - a.depth_m) <= spec.max_vertical_speed * 0.1 + 1e-9
        assert b.surge_mps <= spec.speed + 1e-12 and b.depth_m >= 0.0
        if b.surge_mps > 1e-3:
            assert abs(b.yaw_rate_rps) * spec.min_turn_radius <= b.surge_mps + 1e-9
    # and the ground track itself: three points on it never bend tighter than the radius
    xy = np.array([[s.north_m, s.east_m] for s in track[::5]])
    a, b, c = xy[:-2], xy[1:-1], xy[2:]
    ab, bc, ca = (np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1),
                  np.linalg.norm(a - c, axis=1))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    moving = (ab > 0.2) & (bc > 0.2) & (cross > 1e-9)
    radius = ab[moving] * bc[moving] * ca[moving] / (2 * cross[moving])
    if radius.size:
        assert radius.min() >= spec.min_turn_radius * 0.98


def test_lanes_cover_an_l_shaped_area_at_any_heading():
    area = [(0, 0), (0, 300), (100, 300), (100, 100), (250, 100), (250, 0)]
    poly = np.asarray(area, float)
    for heading_deg in (0.0, 30.0, 90.0, 135.0):
        h = math.radians(heading_deg)
        lanes = lane_pieces(area, 40.0, h)
        across = np.array([-math.sin(h), math.cos(h)])
        along = np.array([math.cos(h), math.sin(h)])
        pieces = [p for lane in lanes for p in lane]
        sc = scenario(survey={"area": area, "lane_spacing": 40.0, "lane_heading": heading_deg})
        flown = [(leg.start, leg.end) for leg in survey_legs(sc) if leg.kind == "lane"]
        # every piece lies inside the area and runs along the heading
        for (a, b) in pieces:
            mid = (np.add(a, b)) / 2
            assert contains(poly, mid[0], mid[1])
            d = np.subtract(b, a)
            assert abs(d @ across) < 1e-6 and d @ along > 0
        assert len(flown) == len(pieces)
        # every point of the area is within half a spacing of a lane as flown (with its
        # run-in and run-out)
        pts = sample_inside(poly, 5.0)
        best = np.full(len(pts), np.inf)
        for (a, b) in flown:
            a, b = np.asarray(a), np.asarray(b)
            t = np.clip((pts - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
            best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * (b - a)), axis=1))
        assert best.max() <= 20.0 + 1e-6
    # a lane across the notch of a U is cut in two
    u_shape = [(0, 0), (0, 300), (150, 300), (150, 200), (50, 200), (50, 100), (150, 100),
               (150, 0)]
    lanes = lane_pieces(u_shape, 40.0, math.radians(90.0))
    assert max(len(lane) for lane in lanes) == 2


def covered_cells(scenario: Scenario, cell: float = 5.0) -> tuple[np.ndarray, np.ndarray,
                                                                  list[tuple[float, float, float]]]:
    """Fly the survey alone; cell centres inside the area and whether each got a sounding,
    and the vehicle's (t, n, e) track."""
    sim = Simulation(scenario)
    chunks, track = [], []
    while sim.mode in (Mode.DIVE, Mode.SURVEY):
        step = sim.step()
        track.append((sim.t, step.nav.north_m, step.nav.east_m))
        if step.ping is not None:
            chunks.append(step.ping.soundings)
    pts = np.vstack(chunks)
    poly = np.asarray(scenario.survey.area, float)
    lo = poly.min(axis=0)
    n_cells = np.ceil((poly.max(axis=0) - lo) / cell).astype(int)
    centers = np.stack(np.meshgrid(lo[0] + (np.arange(n_cells[0]) + 0.5) * cell,
                                   lo[1] + (np.arange(n_cells[1]) + 0.5) * cell,
                                   indexing="ij"), -1).reshape(-1, 2)
    inside = contains(poly, centers[:, 0], centers[:, 1])
    idx = np.floor((pts[:, :2] - lo) / cell).astype(int)
    ok = (idx >= 0).all(axis=1) & (idx < n_cells).all(axis=1)
    hits = np.zeros(n_cells, dtype=bool)
    hits[idx[ok, 0], idx[ok, 1]] = True
    return centers[inside], hits.reshape(-1)[inside], track


def test_skipped_lane_and_sonar_off_leave_gaps_exactly_where_expected():
    sc = scenario(
        vehicle={"min_turn_radius": 10.0},
        survey={"area": [[0, 0], [0, 200], [200, 200], [200, 0]], "depth": 20.0,
                "lane_spacing": 40.0, "skip_lanes": [2], "sonar_off": [[300.0, 340.0]]},
        multibeam={"swath": 90.0},
    )
    centers, hit, track = covered_cells(sc)
    half_swath = (40.0 - 20.0) * math.tan(math.radians(45.0))  # 20 m each side
    # lanes run north at east = 20, 60, (100 skipped), 140, 180: the skipped lane leaves
    # east 80..120 bare, minus what the neighbours' swaths reach
    in_skip = np.abs(centers[:, 1] - 100.0) < 40.0 - half_swath
    # the sonar-off window: the stretch of lane flown during it, one swath either side
    off = np.array([(n, e) for t, n, e in track if 300.0 <= t < 340.0])
    lane_e = float(np.median(off[:, 1]))
    assert np.ptp(off[:, 1]) < 1.0  # it was on one lane, running north or south
    n0, n1 = off[:, 0].min(), off[:, 0].max()
    in_off = ((centers[:, 0] > n0) & (centers[:, 0] < n1)
              & (np.abs(centers[:, 1] - lane_e) < half_swath))
    expected_gap = in_skip | in_off
    # Away from the edges of each gap (one cell, the cells' own size), the truth is exact.
    # At the lane ends the turns sweep the swath sideways: beyond the area's edge minus a turn
    # radius and a half swath, coverage is the turns' business, not the lanes'.
    turns = (centers[:, 0] < 30.0) | (centers[:, 0] > 170.0)
    skip_edge = (np.abs(np.abs(centers[:, 1] - 100.0) - (40.0 - half_swath)) < 5.0) | (
        in_skip & turns)
    off_band = np.abs(centers[:, 1] - lane_e) < half_swath + 5.0
    off_edge = off_band & ((np.abs(centers[:, 0] - n0) < 5.0) | (np.abs(centers[:, 0] - n1) < 5.0)
                           | (np.abs(np.abs(centers[:, 1] - lane_e) - half_swath) < 5.0))
    near_edge = skip_edge | off_edge
    assert (~hit[expected_gap & ~near_edge]).all()
    assert hit[~expected_gap & ~near_edge].all()
    assert (~hit).sum() > 0 and in_off.sum() > 0


def test_frontseat_deadline_timeout_request_and_mission_timer_without_a_bus():
    sc = scenario(survey={"area": [[0, 0], [0, 60], [60, 60], [60, 0]], "depth": 5.0,
                          "lane_spacing": 60.0},
                  frontseat={"handover_deadline": 4.0, "setpoint_timeout": 2.0,
                             "mission_timeout": 400.0})
    sim = Simulation(sc)
    while sim.mode is not Mode.HANDOVER:
        sim.step()
    t_handover = sim.t
    sp = Setpoint(t_s=0, heading_rad=1.0, depth_m=500.0, surge_mps=9.0)
    while sim.t < t_handover + 2.0:
        sim.step()
    assert sim.setpoint(sp) == "clamped"
    assert sim.mode is Mode.BACKSEAT
    while sim.mode is Mode.BACKSEAT:
        sim.step()
    assert sim.mode is Mode.LOITER
    assert sim.t == pytest.approx(t_handover + 2.0 + 2.0, abs=0.25)
    assert sim.setpoint(sp) == "ignored"
    assert sim.frontseat.protocol.request_control(sim.t) is ControlRequest.ARMED
    assert sim.mode is Mode.LOITER  # a request arms the grant...
    assert sim.frontseat.protocol.status(sim.t).control_requested
    sim.step()
    assert sim.mode is Mode.LOITER
    assert sim.setpoint(sp) == "clamped"  # ...the first valid setpoint after it takes control
    assert sim.mode is Mode.BACKSEAT
    assert not sim.frontseat.protocol.status(sim.t).control_requested
    assert sim.frontseat.protocol.request_control(sim.t) is ControlRequest.REFUSED  # in control
    while sim.mode is not Mode.ENDED:
        sim.step()
    modes = [e.mode for e in sim.frontseat.protocol.timeline]
    assert modes == [Mode.DIVE, Mode.SURVEY, Mode.HANDOVER, Mode.BACKSEAT, Mode.LOITER,
                     Mode.BACKSEAT, Mode.LOITER, Mode.SURFACE, Mode.ENDED]
    assert sim.frontseat.protocol.timeline[-2].t == pytest.approx(400.0, abs=0.15)
    legs = survey_legs(sc)
    assert [leg.kind for leg in legs] == ["dive", "lane"]


@settings(max_examples=30, deadline=None)
@given(heading=st.floats(0, 180), skip=st.sets(st.integers(0, 6), max_size=2),
       origin=st.one_of(st.none(), st.tuples(st.floats(-80, 80), st.floats(-179, 179))))
def test_the_announced_survey_is_the_one_flown(heading, skip, origin):
    """What the frontseat tells listeners (a map): the lanes it flies, in its order, inside
    the area, none of those skipped, and the origin in radians."""
    sc = Scenario.model_validate({
        "survey": {"area": [[0, 0], [0, 300], [200, 300], [200, 0]], "lane_spacing": 50.0,
                   "lane_heading": heading, "skip_lanes": sorted(skip)},
        "origin": origin})
    flown = [leg for leg in survey_legs(sc) if leg.kind == "lane"]
    plan = survey_plan(sc)
    assert [(ln.lane, ln.start_m, ln.end_m) for ln in plan.lanes] == [
        (leg.lane, leg.start, leg.end) for leg in flown]
    assert not {ln.lane for ln in plan.lanes} & skip
    assert plan.area_m == [tuple(p) for p in sc.survey.area] and plan.depth_m == sc.survey.depth
    if origin is None:
        assert plan.origin_rad is None
    else:
        assert plan.origin_rad == pytest.approx((math.radians(origin[0]),
                                                 math.radians(origin[1])))
