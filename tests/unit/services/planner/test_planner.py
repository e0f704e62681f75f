"""plan() on random queries in open water, over a seabed of hills and among obstacles: every
returned path is checked with this file's own geometry against the limits, the TRUE seabed
model and the boxes; errors come with their reasons."""

from __future__ import annotations

import math
import statistics

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from schemas.bathymetry import BathymetryModel
from schemas.planning import Obstacle
from services.planner import PlanError, plan
from services.planner.dubins import planar_length
from services.planner.validity import Validity
from tests.helpers.budget import examples

SPEED, RADIUS, VSPEED = 1.5, 15.0, 0.3
MARGIN = 2.0
# A search of SAMPLES // 2 samples and a smoothing an example, ~0.5-0.9 s each: counted by
# tests/helpers/budget.py, which draws a quarter of them in `make test-fast`.
SLOW = examples(12, suppress=(HealthCheck.too_slow, HealthCheck.filter_too_much))


# -- the test's own geometry -----------------------------------------------------------------

def hills(spec: list[tuple[float, float, float, float]], base_m: float = 80.0,
          origin=(-400.0, -400.0), cells: int = 160, cell_m: float = 5.0) -> BathymetryModel:
    """A plane grid sampled from Gaussian hills (north, east, height, width): the depth and
    the exact slope at each cell centre."""
    cn = origin[0] + (np.arange(cells) + 0.5) * cell_m
    ce = origin[1] + (np.arange(cells) + 0.5) * cell_m
    gn, ge = np.meshgrid(cn, ce, indexing="ij")
    depth = np.full(gn.shape, base_m)
    d_north, d_east = np.zeros(gn.shape), np.zeros(gn.shape)
    for n0, e0, height, width in spec:
        bump = height * np.exp(-((gn - n0) ** 2 + (ge - e0) ** 2) / (2 * width**2))
        depth -= bump
        d_north += bump * (gn - n0) / width**2
        d_east += bump * (ge - e0) / width**2
    return BathymetryModel(t_s=0.0, origin_m=origin, cell_m=cell_m,
                           planes=np.stack([depth, d_north, d_east], axis=-1))


def in_box(points: np.ndarray, ob: Obstacle, margin: float) -> np.ndarray:
    c, s = math.cos(ob.yaw_rad), math.sin(ob.yaw_rad)
    dn, de = points[:, 0] - ob.center_m[0], points[:, 1] - ob.center_m[1]
    along, across = dn * c + de * s, -dn * s + de * c
    return ((np.abs(along) <= ob.size_m[0] / 2 + margin)
            & (np.abs(across) <= ob.size_m[1] / 2 + margin)
            & (points[:, 2] >= ob.top_depth_m - margin)
            & (points[:, 2] <= ob.bottom_depth_m + margin))


def inside_polygon(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Crossing-number test, written here rather than borrowed."""
    inside = np.zeros(len(pts), dtype=bool)
    for (a_n, a_e), (b_n, b_e) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        straddles = (a_e > pts[:, 1]) != (b_e > pts[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            n_cross = a_n + (pts[:, 1] - a_e) * (b_n - a_n) / (b_e - a_e)
        inside ^= straddles & (pts[:, 0] < n_cross)
    return inside


def turn_radii(xy: np.ndarray) -> np.ndarray:
    a, b, c = xy[:-2], xy[1:-1], xy[2:]
    area2 = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    prod = (np.linalg.norm(b - a, axis=1) * np.linalg.norm(c - b, axis=1)
            * np.linalg.norm(c - a, axis=1))
    with np.errstate(divide="ignore", over="ignore"):
        return np.where(area2 > 1e-12, prod / (2 * area2), np.inf)


def optimum(start, goal) -> float:
    """The Dubins-airplane lower bound, from the (separately verified) planar length."""
    planar = float(planar_length((start[0], start[1], math.radians(start[3])),
                                 (goal[0], goal[1], math.radians(goal[3])), RADIUS))
    dz = abs(goal[2] - start[2])
    return max(math.hypot(planar, dz), dz / (VSPEED / SPEED))


def assert_flyable(result, start, goal, *, seabed=None, min_altitude=0.0, obstacles=(),
                   max_depth=math.inf, area=None):
    p = np.asarray(result.path)
    assert p.ndim == 2 and p.shape[1] == 3 and len(p) >= 2 and np.all(np.isfinite(p))
    assert np.linalg.norm(p[0] - np.asarray(start[:3])) <= 0.5
    assert np.linalg.norm(p[-1] - np.asarray(goal[:3])) <= 0.5
    d = np.diff(p, axis=0)
    for k, want in ((0, start[3]), (-1, goal[3])):
        got = math.degrees(math.atan2(d[k, 1], d[k, 0]))
        assert abs((got - want + 180) % 360 - 180) <= 5.0
    seg = np.linalg.norm(d, axis=1)
    assert seg.max() <= 1.0 + 1e-9
    assert result.length == pytest.approx(seg.sum(), rel=1e-9)
    # Turn radius in plan (where the vehicle turns), from each three consecutive points.
    assert turn_radii(p[:, :2]).min() >= 0.95 * RADIUS
    moving = seg > 1e-9
    assert np.max(np.abs(d[moving, 2]) / seg[moving]) * SPEED <= VSPEED + 1e-6
    assert p[:, 2].min() >= -1e-9 and p[:, 2].max() <= max_depth + 1e-9
    if seabed is not None:
        altitude = seabed.depth_at(p[:, 0], p[:, 1]) - p[:, 2]
        assert altitude.min() >= min_altitude - 1e-9
    for ob in obstacles:
        assert not in_box(p, ob, MARGIN).any()
    if area is not None:
        assert inside_polygon(np.asarray(area, float), p).all()
    assert result.stage in ("rrt_star", "smoothed")


# -- strategies -------------------------------------------------------------------------------

headings = st.floats(-180.0, 180.0)


@st.composite
def free_query(draw):
    start = (draw(st.floats(-50, 50)), draw(st.floats(-50, 50)), draw(st.floats(5, 150)),
             draw(headings))
    dist = draw(st.floats(20, 350))
    bearing = draw(st.floats(-math.pi, math.pi))
    goal = (start[0] + dist * math.cos(bearing), start[1] + dist * math.sin(bearing),
            draw(st.floats(5, 150)), draw(headings))
    return start, goal


hill = st.tuples(st.floats(-150, 150), st.floats(-150, 150), st.floats(5, 30), st.floats(15, 60))


def flat_around(seabed: BathymetryModel, ne, radius_m: float = 2 * RADIUS) -> float:
    """How much the seabed varies within radius_m of a point (m)."""
    ang, rad = np.meshgrid(np.linspace(0, 2 * math.pi, 24), np.linspace(0, radius_m, 6))
    depth = seabed.depth_at(ne[0] + rad * np.cos(ang), ne[1] + rad * np.sin(ang))
    return float(depth.max() - depth.min())


@st.composite
def hill_query(draw):
    """Start and goal near the bottom, either side of a hill (and maybe others). Each stands on
    flat ground two turn radii wide, so that the query can be answered: the vehicle can leave
    and arrive with any heading (a goal on a steep flank, facing downhill, cannot be reached)."""
    dist = draw(st.floats(100, 320))
    bearing = draw(st.floats(-math.pi, math.pi))
    axis = np.array([math.cos(bearing), math.sin(bearing)])
    mid = 0.5 * dist * axis + np.array([-axis[1], axis[0]]) * draw(st.floats(-20, 20))
    spec = [(float(mid[0]), float(mid[1]), draw(st.floats(10, 40)), draw(st.floats(15, 50)))]
    seabed = hills(spec + draw(st.lists(hill, max_size=2)), base_m=100.0)
    min_alt = draw(st.floats(2, 8))

    def state(ne):
        assume(flat_around(seabed, ne) < 1.0)
        bed = float(seabed.depth_at(*ne))
        depth = bed - min_alt - draw(st.floats(1.0, 15.0))
        return (float(ne[0]), float(ne[1]), depth,
                math.degrees(bearing) + draw(st.floats(-90, 90)))

    return state(np.zeros(2)), state(dist * axis), seabed, min_alt


# Searches that must find something (a path round a wall, over a hill) draw a fixed number
# of samples rather than run for a time: what a second buys depends on how busy the machine
# is, and a test of the path must not. About what 1 s of search draws on this machine, idle.
SAMPLES = 300

# -- properties -------------------------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(free_query(), st.integers(0, 2**16))
def test_free_space_paths_are_flyable_and_no_shorter_than_the_optimum(query, seed):
    start, goal = query
    result = plan(start, goal, SPEED, RADIUS, VSPEED, budget_s=0.2, seed=seed)
    assert_flyable(result, start, goal)
    # Chords cut the arcs a little: allow 0.1% under the continuous lower bound.
    assert result.length >= optimum(start, goal) * (1 - 1e-3)


@SLOW
@given(hill_query(), st.integers(0, 2**16))
def test_paths_over_hills_keep_their_altitude_over_the_true_seabed(query, seed):
    start, goal, seabed, min_alt = query
    # Half the mission's budget: flyable is owed at any budget (bench/planner.py measures
    # what the budget buys).
    result = plan(start, goal, SPEED, RADIUS, VSPEED, seed=seed, seabed=seabed,
                  min_altitude=min_alt, iterations=SAMPLES // 2)
    assert_flyable(result, start, goal, seabed=seabed, min_altitude=min_alt)


@st.composite
def obstacle_query(draw):
    """Start and goal either side of one to three boxes standing near the line between them,
    over a seabed with a hill in the middle, or none."""
    dist = draw(st.floats(120, 320))
    bearing = draw(st.floats(-math.pi, math.pi))
    axis = np.array([math.cos(bearing), math.sin(bearing)])
    normal = np.array([-axis[1], axis[0]])
    start = (0.0, 0.0, draw(st.floats(20, 60)), math.degrees(bearing) + draw(st.floats(-60, 60)))
    goal = (*(dist * axis), draw(st.floats(20, 60)),
            math.degrees(bearing) + draw(st.floats(-60, 60)))
    obstacles = []
    for _ in range(draw(st.integers(1, 3))):
        centre = axis * dist * draw(st.floats(0.3, 0.7)) + normal * draw(st.floats(-25, 25))
        top = draw(st.floats(5, 50))
        obstacles.append(Obstacle(
            center_m=(float(centre[0]), float(centre[1])),
            size_m=(draw(st.floats(5, 50)), draw(st.floats(3, 20))),
            yaw_rad=draw(st.floats(-math.pi, math.pi)), top_depth_m=top,
            bottom_depth_m=top + draw(st.floats(5, 60))))
    # Room to turn away from a box: none within two turn radii of the start or the goal.
    ends = np.array([start[:3], goal[:3]])
    assume(not any(in_box(ends, ob, MARGIN + 2 * RADIUS).any() for ob in obstacles))
    seabed = None
    if draw(st.booleans()):
        mid = 0.5 * dist * axis
        seabed = hills([(float(mid[0]), float(mid[1]), draw(st.floats(5, 15)), 40.0)], 120.0)
    return start, goal, obstacles, seabed


@SLOW
@given(obstacle_query(), st.integers(0, 2**16))
def test_paths_among_obstacles_hit_none(query, seed):
    start, goal, obstacles, seabed = query
    result = plan(start, goal, SPEED, RADIUS, VSPEED, seed=seed, seabed=seabed,
                  min_altitude=3.0, obstacles=obstacles, margin=MARGIN, iterations=SAMPLES // 2)
    assert_flyable(result, start, goal, seabed=seabed, min_altitude=3.0, obstacles=obstacles)


def test_fifty_free_space_queries_are_within_three_percent_of_the_optimum():
    """Steep climbs (helices), medium and shallow ones, 1 s budget each."""
    rng = np.random.default_rng(7)
    ratios = []
    for i in range(50):
        dist = rng.uniform(60, 400)
        bearing = rng.uniform(-math.pi, math.pi)
        steepness = (0.3, 1.2, 2.5, 5.0)[i % 4]  # climb over what the planar path allows
        dz = float(np.clip(steepness * dist * VSPEED / SPEED, 1.0, 120.0)) * rng.choice([-1, 1])
        start = (0.0, 0.0, 70.0 - dz / 2, math.degrees(rng.uniform(-math.pi, math.pi)))
        goal = (dist * math.cos(bearing), dist * math.sin(bearing), 70.0 + dz / 2,
                math.degrees(rng.uniform(-math.pi, math.pi)))
        result = plan(start, goal, SPEED, RADIUS, VSPEED, seed=i, iterations=SAMPLES)
        assert_flyable(result, start, goal)
        ratios.append(result.length / optimum(start, goal))
    assert statistics.median(ratios) <= 1.03
    assert min(ratios) >= 1 - 1e-3


def test_smoothing_shortens_a_path_around_an_obstacle():
    wall = Obstacle(center_m=(150.0, 0.0), size_m=(10.0, 80.0), yaw_rad=0.0, top_depth_m=0.0,
                    bottom_depth_m=200.0)
    start, goal = (0.0, 0.0, 30.0, 0.0), (300.0, 0.0, 30.0, 0.0)
    result = plan(start, goal, SPEED, RADIUS, VSPEED, seed=3, obstacles=[wall],
                  iterations=SAMPLES, smooth_time_s=None)
    assert_flyable(result, start, goal, obstacles=[wall])
    assert result.stage == "smoothed", result.note
    assert result.length < result.rrt_length
    assert set(result.timings) >= {"rrt_star", "smoothing"}


def test_a_smoothing_limit_spent_on_building_returns_the_search_path():
    """The limit covers the whole smoothing: with none left after building the program, IPOPT
    is not started and the checked search path is the answer."""
    wall = Obstacle(center_m=(150.0, 0.0), size_m=(10.0, 80.0), yaw_rad=0.0, top_depth_m=0.0,
                    bottom_depth_m=200.0)
    start, goal = (0.0, 0.0, 30.0, 0.0), (300.0, 0.0, 30.0, 0.0)
    result = plan(start, goal, SPEED, RADIUS, VSPEED, seed=3, obstacles=[wall],
                  smooth_time_s=1e-6, iterations=SAMPLES)
    assert result.stage == "rrt_star"
    assert "building" in result.note
    assert result.timings["smoothing_solve"] == 0.0
    assert_flyable(result, start, goal, obstacles=[wall])


def test_a_path_stays_in_its_area():
    area = [(-20.0, -60.0), (320.0, -60.0), (320.0, 60.0), (200.0, 60.0), (200.0, 5.0),
            (100.0, 5.0), (100.0, 60.0), (-20.0, 60.0)]  # a U: the middle is cut out
    start, goal = (0.0, 30.0, 20.0, 0.0), (300.0, 30.0, 20.0, 0.0)  # the cut-out between
    result = plan(start, goal, SPEED, RADIUS, VSPEED, seed=1, area=area, iterations=SAMPLES,
                  smooth_time_s=None)
    assert_flyable(result, start, goal, area=area)


U_AREA = [(-20.0, -60.0), (320.0, -60.0), (320.0, 60.0), (200.0, 60.0), (200.0, 5.0),
          (100.0, 5.0), (100.0, 60.0), (-20.0, 60.0)]


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**16))
def test_the_area_check_agrees_with_the_crossing_number_and_takes_the_edges(seed):
    rng = np.random.default_rng(seed)
    v = Validity(area=U_AREA)
    pts = np.column_stack([rng.uniform(-40, 340, 500), rng.uniform(-80, 80, 500),
                           np.full(500, 10.0)])
    want = inside_polygon(np.asarray(U_AREA), pts)
    assert (v.valid_points(pts) == want).all()
    assert v.valid(pts) == want.all()
    assert ("outside the area" in v.problems(pts)) == (not want.all())
    # Every corner, and points along every edge, are in the area.
    poly = np.asarray(U_AREA)
    t = rng.uniform(0, 1, (len(poly), 1))
    edge = np.vstack([poly, poly + t * (np.roll(poly, -1, axis=0) - poly)])
    edge = np.column_stack([edge, np.full(len(edge), 10.0)])
    assert v.valid_points(edge).all() and v.problems(edge) == []


@settings(max_examples=100, deadline=None)
@given(n=st.floats(-100, 100), e=st.floats(-100, 100), length=st.floats(0.5, 30),
       width=st.floats(0.5, 30), yaw=st.floats(-math.pi, math.pi), margin=st.floats(0, 5),
       seed=st.integers(0, 2**16))
def test_an_inflated_box_is_the_obstacle_grown_by_the_margin_with_square_corners(
        n, e, length, width, yaw, margin, seed):
    ob = Obstacle(center_m=(n, e), size_m=(length, width), yaw_rad=yaw, top_depth_m=20.0,
                  bottom_depth_m=30.0)
    c, s = math.cos(yaw), math.sin(yaw)
    corners = [(n + a * c * length / 2 - b * s * width / 2, e + a * s * length / 2
                + b * c * width / 2) for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    grown = shapely.Polygon(corners).buffer(margin, join_style="mitre")
    reach = 0.5 * math.hypot(length, width) + 2 * margin + 1
    rng = np.random.default_rng(seed)
    pts = np.column_stack([n + rng.uniform(-reach, reach, 400), e + rng.uniform(-reach, reach, 400),
                           np.full(400, 25.0)])
    # Away from the outline, where rounding could go either way.
    clear = shapely.distance(grown.exterior, shapely.points(pts[:, :2])) > 1e-6
    (box,) = Validity(obstacles=[ob], margin_m=margin).boxes
    got = box.inside(pts)
    assert (got[clear] == shapely.contains_xy(grown, pts[clear, 0], pts[clear, 1])).all()
    assert (box.distance(pts)[got] == 0).all()


def test_without_smoothing_the_search_path_is_returned():
    wall = Obstacle(center_m=(150.0, 0.0), size_m=(10.0, 80.0), yaw_rad=0.0, top_depth_m=0.0,
                    bottom_depth_m=200.0)
    start, goal = (0.0, 0.0, 30.0, 0.0), (300.0, 0.0, 30.0, 0.0)
    result = plan(start, goal, obstacles=[wall], smooth=False, iterations=SAMPLES)
    assert result.stage == "rrt_star" and result.note
    assert_flyable(result, start, goal, obstacles=[wall])


def test_a_query_that_is_already_at_its_goal_is_answered_at_once():
    result = plan((10, 20, 30, 40), (10, 20, 30, 40))
    assert result.length == 0.0
    assert np.allclose(result.path, [[10, 20, 30], [10, 20, 30]])


def test_the_callers_arrays_are_left_alone():
    start, goal = np.array([0.0, 0.0, 10.0, 45.0]), np.array([200.0, 50.0, 20.0, 90.0])
    plan(start, goal, budget_s=0.1)
    assert start.tolist() == [0.0, 0.0, 10.0, 45.0]
    assert goal.tolist() == [200.0, 50.0, 20.0, 90.0]


# -- errors -----------------------------------------------------------------------------------

FLAT = hills([], base_m=50.0)
BOX = Obstacle(center_m=(100.0, 0.0), size_m=(20.0, 10.0), yaw_rad=0.5, top_depth_m=10.0,
               bottom_depth_m=50.0)


@pytest.mark.parametrize("kwargs, reason", [
    (dict(goal=(100, 0, 55, 0), seabed=FLAT), "goal_invalid"),  # below the seabed
    (dict(goal=(100, 0, 55, 0), seabed=50.0), "goal_invalid"),  # a flat seabed by its depth
    (dict(goal=(100, 0, 47, 0), seabed=FLAT, min_altitude=5), "goal_invalid"),  # too low
    (dict(goal=(100, 0, 30, 0), obstacles=[BOX]), "goal_invalid"),  # inside the box
    (dict(start=(0, 0, 48, 0), seabed=FLAT, min_altitude=5), "start_invalid"),
    (dict(start=(0, 0, -1, 0)), "start_invalid"),  # above the surface
    (dict(start=(0, 0, 90, 0), max_depth=80), "start_invalid"),
    (dict(start=(500, 0, 10, 0), area=[(-50, -50), (300, -50), (300, 50), (-50, 50)]),
     "start_invalid"),
    (dict(speed=0.0), "invalid_request"),
    (dict(max_vertical_speed=1.5), "invalid_request"),  # cannot climb faster than it goes
    (dict(min_turn_radius=-1.0), "invalid_request"),
    (dict(budget_s=0.0), "invalid_request"),
    (dict(seed=-1), "invalid_request"),
    (dict(start=(0, 0, 10)), "invalid_request"),
    (dict(goal=(math.nan, 0, 10, 0)), "invalid_request"),
])
def test_bad_queries_fail_with_a_reason(kwargs, reason):
    args = dict(start=(0, 0, 20, 0), goal=(200, 0, 20, 0), budget_s=0.1) | kwargs
    with pytest.raises(PlanError) as info:
        plan(**args)
    assert info.value.reason == reason
    assert str(info.value)


def test_no_path_through_a_blocked_corridor():
    corridor = [(-50.0, -40.0), (350.0, -40.0), (350.0, 40.0), (-50.0, 40.0)]
    wall = Obstacle(center_m=(150.0, 0.0), size_m=(10.0, 200.0), yaw_rad=0.0, top_depth_m=0.0,
                    bottom_depth_m=500.0)
    with pytest.raises(PlanError) as info:
        plan((0, 0, 20, 0), (300, 0, 20, 0), budget_s=0.2, area=corridor, obstacles=[wall])
    assert info.value.reason == "no_path"
