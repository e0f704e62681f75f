"""The detector's algorithm on synthetic multibeam surveys, checked against their ground truth.

Clouds come from sim_frontseat/clouds.py: lanes of pings whose beams are ray-cast onto a
seabed with targets on it, with range noise, false echoes and holes. Every expectation is the
generator's truth (where a target is, how big, where no sounding fell), never detect's own
numbers.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.spatial import cKDTree

from schemas.bathymetry import BathymetryModel
from schemas.geometry import contains
from schemas.report import ReportGap, ReportTarget
from services.detector import detect as detect_any
from services.detector.gaps import find_gaps
from services.detector.targets import (
    grow_to_seabed,
    min_area_rect,
    rect_size_yaw,
    sampling_steps,
)
from sim_frontseat.clouds import (
    BoxTarget,
    Cloud,
    CylinderTarget,
    Disc,
    Hill,
    Lawnmower,
    LShape,
    RectHole,
    Seabed,
    TruthTarget,
    survey,
)
from tests.helpers.budget import examples

CELL = 5.0
# The test survey: 120 x 140 m, five lanes 35 m apart flown at 8 m over a seabed about 26 m
# deep, 128 beams over 120 degrees at 4 Hz and 1.5 m/s. Soundings fall 0.4 m apart along
# track and 0.3 to 1.3 m across it: a few per m^2 at the swath edges, about ten under the
# keel. A box's side is only known to about one sounding spacing (plus the horizontal part of
# the range noise at the swath edges, where beams graze): up to 0.4 m here, 20 % of a 2 m
# object. So the random targets are 2.5 m across or more; smaller ones, in the fixed cases,
# are held to what their sampling allows.
PLAN = Lawnmower(n0=0.0, n1=120.0, e0=0.0, e1=140.0, lanes_e=(0.0, 35.0, 70.0, 105.0, 140.0),
              depth_m=8.0, beams=128, rate_hz=4.0)
CENTRE = (60.0, 70.0)


def detect(soundings, area, *args, **kw):
    """detect() told the test survey's own ping spacing (speed over ping rate), as the service
    tells it the mission's."""
    kw.setdefault("ping_spacing", PLAN.speed_mps / PLAN.rate_hz)
    return detect_any(soundings, area, *args, **kw)
SLOTS = [(30.0, 35.0), (30.0, 105.0), (90.0, 35.0), (90.0, 105.0)]  # one target each


# A survey a property example, of ~0.1-0.2 s each (generation and detection): counted by
# tests/helpers/budget.py, which draws a quarter of them in `make test-fast`.
SURVEYS = (HealthCheck.too_slow, HealthCheck.filter_too_much)


def seabed(depth: float, slope: tuple[float, float], hills: list[Hill]) -> Seabed:
    """A seabed `depth` m deep at the centre of the test area."""
    d0 = depth - slope[0] * CENTRE[0] - slope[1] * CENTRE[1]
    return Seabed(depth=d0, slope=slope, hills=hills, roughness=0.0)


hill = st.builds(
    Hill,
    center=st.tuples(st.floats(0, 120), st.floats(0, 140)),
    height=st.floats(-3.0, 3.0),
    sigma=st.floats(25.0, 50.0),
)
beds = st.builds(
    seabed,
    depth=st.floats(24.0, 28.0),
    slope=st.tuples(st.floats(-0.02, 0.02), st.floats(-0.02, 0.02)),
    hills=st.lists(hill, max_size=3),
)


@st.composite
def target_at(draw: st.DrawFn, slot: tuple[float, float]) -> BoxTarget | CylinderTarget:
    centre = (slot[0] + draw(st.floats(-5, 5)), slot[1] + draw(st.floats(-5, 5)))
    height = draw(st.floats(1.0, 3.0))
    if draw(st.booleans()):
        length = draw(st.floats(2.5, 14.0))
        width = draw(st.floats(2.5, max(2.5, min(length, 12.0))))
        return BoxTarget(kind="box", center=centre, size=(length, width, height),
                         yaw=draw(st.floats(0.0, 180.0)))
    return CylinderTarget(kind="cylinder", center=centre, radius=draw(st.floats(1.25, 3.0)),
                          height=height)


@st.composite
def targets(draw: st.DrawFn) -> list[BoxTarget | CylinderTarget]:
    slots = draw(st.lists(st.sampled_from(range(4)), min_size=1, max_size=4, unique=True))
    return [draw(target_at(SLOTS[k])) for k in slots]


def match(found: list[ReportTarget], truth: TruthTarget) -> ReportTarget:
    """The reported target nearest the true one; fails if none is within 1 m."""
    assert found, f"nothing found, expected {truth}"
    dist = [np.hypot(t.center[0] - truth.center[0], t.center[1] - truth.center[1]) for t in found]
    k = int(np.argmin(dist))
    assert dist[k] <= 1.0, f"nearest target is {dist[k]:.2f} m from {truth}: {found[k]}"
    return found[k]


def check_target(t: ReportTarget, truth: TruthTarget, noise_m: float) -> None:
    length, width, height = t.size
    # top_depth is the shallowest sounding, and the shallowest of n noisy soundings sits about
    # sigma * sqrt(2 ln n) over the true top: 3.4 sigma for a few hundred. Two sigma more makes
    # a miss rarer than 1e-4 per target whatever n is (a seeded example at 0.0625 m of noise
    # and 303 soundings came out 0.31 m high: 5 sigma).
    bias = noise_m * (math.sqrt(2 * math.log(max(t.points, 2))) + 2.0)
    assert abs(t.top_depth - truth.top_depth) <= max(0.3, bias), (t, truth)
    assert abs(length - truth.length) <= 0.2 * truth.length, (t, truth)
    assert abs(width - truth.width) <= 0.2 * truth.width, (t, truth)
    assert length >= width
    assert 0.0 <= t.yaw < 180.0
    # Height is the highest sounding over the local seabed: the true height, give or take the
    # noise of the highest sounding and the hills' curvature under a wide target.
    assert truth.height - 0.3 <= height <= truth.height + 0.3 + 4 * noise_m, (t, truth)
    if truth.kind == "box" and truth.length >= 1.5 * truth.width and truth.length >= 4.0:
        off = abs((t.yaw - truth.yaw_deg + 90.0) % 180.0 - 90.0)
        assert off <= 10.0, (t, truth)


def assert_covered(cloud: Cloud, truth: TruthTarget) -> None:
    """The test's own premise: the swaths saw the whole target and the ground around it."""
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    for r in (0.0, truth.radius_m, truth.radius_m + 3.0):
        n = truth.center[0] + r * np.cos(ang)
        e = truth.center[1] + r * np.sin(ang)
        assert cloud.covered(n, e).all(), f"the survey does not cover {truth}"


# -- targets ------------------------------------------------------------------------------


def test_the_papers_wreck_and_cylinder_are_found():
    """The paper's mission: 35 m altitude, 256 beams at 2 Hz, lanes 70 m apart, a 5 m hill."""
    plan = Lawnmower(n0=0.0, n1=150.0, e0=0.0, e1=210.0, lanes_e=(0.0, 70.0, 140.0, 210.0),
                  depth_m=10.0, beams=256, rate_hz=2.0, noise_m=0.05)
    bed = Seabed(depth=45.0, hills=[Hill(center=(120.0, 150.0), height=5.0, sigma=40.0)],
                 roughness=0.0)
    wreck = BoxTarget(kind="box", center=(100.0, 95.0), size=(14.0, 12.0, 3.0), yaw=30.0)
    cylinder = CylinderTarget(kind="cylinder", center=(40.0, 40.0), radius=1.0, height=2.0)
    cloud = survey(plan, bed, [wreck, cylinder], spikes=1e-4, strays=20, seed=7)
    result = detect(cloud.soundings, cloud.area)
    assert len(result.targets) == 2, result.targets
    for truth in cloud.targets:
        assert_covered(cloud, truth)
        t = match(result.targets, truth)
        assert abs(t.top_depth - truth.top_depth) <= 0.3, (t, truth)
        # Pings 0.75 m apart measure a box to about one ping spacing: 5 % of the wreck, but
        # more than 20 % of the 2 m cylinder, so that one gets the spacing as its tolerance.
        tol = max(0.2 * truth.width, 0.75)
        assert abs(t.size[0] - truth.length) <= tol, (t, truth)
        assert abs(t.size[1] - truth.width) <= tol, (t, truth)
    wreck_found = match(result.targets, cloud.targets[0])
    assert abs(wreck_found.size[0] - 14.0) <= 0.2 * 14.0
    assert abs(wreck_found.size[1] - 12.0) <= 0.2 * 12.0
    assert abs(wreck_found.size[2] - 3.0) <= 0.3
    assert abs(wreck_found.yaw - 30.0) <= 5.0
    assert wreck_found.points > 100
    assert [t.id for t in result.targets] == list(range(len(result.targets)))


@examples(40, suppress=SURVEYS)
@given(bed=beds, objects=targets(), noise=st.floats(0.02, 0.1), seed=st.integers(0, 2**16))
# A 2.9 m box under the keel: the beams just past its top's edges fall to the seabed 0.53 m
# beyond, two steps of its sampling, and halfway to them the box came out 3.02 m for 2.5.
@example(bed=Seabed(depth=24.98, slope=(0.0, 0.0),
                    hills=[Hill(center=(0.0019, 0.0086), height=1.0, sigma=34.84)],
                    roughness=0.0),
         objects=[BoxTarget(kind="box", center=(30.0, 35.0), size=(2.5, 2.5, 2.906), yaw=0.0),
                  CylinderTarget(kind="cylinder", center=(32.43, 105.0), radius=1.25,
                                 height=1.0)],
         noise=0.02, seed=0)
def test_every_target_a_metre_or_taller_is_found(bed, objects, noise, seed):
    cloud = survey(replace(PLAN, noise_m=noise), bed, objects, spikes=1e-4,
                   strays=10, seed=seed)
    result = detect(cloud.soundings, cloud.area)
    for truth in cloud.targets:
        assert_covered(cloud, truth)
        check_target(match(result.targets, truth), truth, noise)
    assert len(result.targets) == len(cloud.targets), result.targets


@pytest.mark.parametrize("noise", [0.02, 0.1])
def test_targets_just_a_metre_tall_are_found_at_every_noise_level(noise):
    objects = [
        BoxTarget(kind="box", center=SLOTS[0], size=(3.0, 2.5, 1.0), yaw=20.0),
        BoxTarget(kind="box", center=SLOTS[1], size=(12.0, 10.0, 1.0), yaw=125.0),
        CylinderTarget(kind="cylinder", center=SLOTS[2], radius=1.25, height=1.0),
        BoxTarget(kind="box", center=SLOTS[3], size=(14.0, 12.0, 3.0), yaw=75.0),
    ]
    bed = seabed(26.0, (0.015, -0.01), [Hill(center=(60.0, 70.0), height=3.0, sigma=30.0)])
    cloud = survey(replace(PLAN, noise_m=noise), bed, objects, spikes=1e-4,
                   seed=11)
    result = detect(cloud.soundings, cloud.area)
    for truth in cloud.targets:
        check_target(match(result.targets, truth), truth, noise)
    assert len(result.targets) == 4


@examples(30, suppress=SURVEYS)
@given(bed=beds, noise=st.floats(0.02, 0.1), spikes=st.floats(0.0, 2e-3),
       strays=st.integers(0, 60), seed=st.integers(0, 2**16))
def test_an_empty_hilly_seabed_has_no_target(bed, noise, spikes, strays, seed):
    cloud = survey(replace(PLAN, noise_m=noise), bed, spikes=spikes,
                   strays=strays, seed=seed)
    result = detect(cloud.soundings, cloud.area)
    assert result.targets == []


def test_a_few_stray_echoes_together_are_no_target_but_a_small_object_is():
    bed = seabed(26.0, (0.0, 0.0), [])
    cloud = survey(PLAN, bed, seed=3)
    rng = np.random.default_rng(0)
    # Four echoes hanging 1 m over the seabed within half a metre of each other.
    strays = np.column_stack([30 + rng.normal(0, 0.2, 4), 35 + rng.normal(0, 0.2, 4),
                              np.full(4, 25.0)])
    # A 1.5 m cylinder, the smallest object worth a pass.
    small = survey(PLAN, bed, [CylinderTarget(kind="cylinder", center=SLOTS[3], radius=0.75,
                                              height=1.0)], seed=3)
    assert detect(np.vstack([cloud.soundings, strays]), cloud.area).targets == []
    found = detect(small.soundings, small.area).targets
    assert len(found) == 1
    assert np.hypot(found[0].center[0] - SLOTS[3][0], found[0].center[1] - SLOTS[3][1]) < 1.0


# -- the seabed ---------------------------------------------------------------------------


@examples(25, suppress=SURVEYS)
@given(bed=beds, objects=targets(), noise=st.floats(0.02, 0.1), seed=st.integers(0, 2**16))
def test_the_bathymetry_follows_the_seabed_under_the_soundings(bed, objects, noise, seed):
    cloud = survey(replace(PLAN, noise_m=noise), bed, objects, seed=seed)
    result = detect(cloud.soundings, cloud.area)
    bathy = result.bathymetry
    assert isinstance(bathy, BathymetryModel)
    # The grid covers the area with a margin of one cell.
    lo = np.min(cloud.area, axis=0)
    hi = np.max(cloud.area, axis=0)
    assert np.all(np.asarray(bathy.origin_m) <= lo - CELL + 1e-9)
    assert np.all(np.asarray(bathy.origin_m) + np.asarray(bathy.shape) * CELL >= hi + CELL)
    n, e = cloud.soundings[:, 0].astype(float), cloud.soundings[:, 1].astype(float)
    inside = contains(np.asarray(cloud.area), n, e)
    # Where there are soundings of the seabed itself; under a target the seabed is interpolated,
    # so allow it half the minimum target height.
    near = cloud.near_target(n, e, 1.0)
    err = bathy.depth_at(n, e) - cloud.seabed.depth_at(n, e)
    # A plane cannot follow a hill's curvature k inside a cell of side c: k c^2 / 6 at the
    # corners of a cell on a paraboloid. Bound k by the Gaussians' peak curvatures.
    curvature = sum(abs(h.height) / h.sigma**2 for h in cloud.seabed.hills)
    assert np.max(np.abs(err[inside & ~near])) <= 3 * noise + curvature * CELL**2 / 6
    assert np.sqrt(np.mean(err[inside & ~near] ** 2)) <= noise
    if near.any():
        assert np.max(np.abs(err[inside & near])) <= 0.25
    # And it is defined everywhere, gaps and margin included.
    g = np.stack(np.meshgrid(np.linspace(-20, 140, 40), np.linspace(-20, 160, 40)), -1)
    assert np.isfinite(bathy.depth_at(g[..., 0], g[..., 1])).all()


# -- gaps ---------------------------------------------------------------------------------


def shoelace(poly) -> float:
    """Signed area, positive counter-clockwise in (north, east): the test's own formula."""
    p = np.asarray(poly, float)
    return 0.5 * float(p[:, 0] @ np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) @ p[:, 1])


def check_gaps(cloud: Cloud, result, area: np.ndarray) -> None:
    """Found gaps and the truly uncovered part of the area agree but for a one-cell border."""
    for gap, cells in zip(result.gaps, result.gap_cells, strict=True):
        assert isinstance(gap, ReportGap)
        assert gap.area == pytest.approx(cells * CELL**2)
        poly = np.asarray(gap.polygon)
        assert shapely.LinearRing(poly).is_simple
        # The outline holds its cells, and any covered island that overlapping holes enclose
        # (the cell-for-cell check of outlines and islands is find_gaps' own test below).
        assert shoelace(poly) >= gap.area - 1e-6
    assert [g.id for g in result.gaps] == list(range(len(result.gaps)))

    step = 0.5
    lo, hi = area.min(axis=0) - 2 * CELL, area.max(axis=0) + 2 * CELL
    gn, ge = np.meshgrid(np.arange(lo[0], hi[0], step), np.arange(lo[1], hi[1], step),
                         indexing="ij")
    in_area = contains(area, gn, ge)
    # Covered is where soundings really fell (within a metre), not the swaths' geometry: a
    # strip of seabed between two holes thinner than the raster is still sounded.
    # An unbalanced tree builds in half the time and answers the same.
    tree = cKDTree(cloud.soundings[:, :2], balanced_tree=False, compact_nodes=False)
    dist, _ = tree.query(np.column_stack([gn.ravel(), ge.ravel()]), distance_upper_bound=1.0)
    empty = in_area & ~np.isfinite(dist).reshape(gn.shape)
    in_gap = np.zeros(gn.shape, dtype=bool)
    for gap in result.gaps:
        in_gap |= contains(np.asarray(gap.polygon), gn, ge)
    reach = CELL * np.sqrt(2.0) / step  # a cell's diagonal, in raster steps
    deep_empty = (ndimage.distance_transform_edt(empty) > reach) & (
        ndimage.distance_transform_edt(in_area) > reach
    )
    deep_covered = ndimage.distance_transform_edt(~empty) > reach
    assert not (deep_empty & ~in_gap).any(), "part of a hole is not in any gap"
    # Outside the area counts as covered: no gap reaches more than a cell beyond it either.
    assert not (deep_covered & in_gap).any(), "a gap reaches into covered ground"


def extent(h: RectHole | LShape | Disc) -> tuple[float, float, float, float]:
    """(n0, e0, n1, e1) of a hole's bounding box."""
    if isinstance(h, RectHole):
        return (h.n0, h.e0, h.n1, h.e1)
    if isinstance(h, LShape):
        return (min(h.a.n0, h.b.n0), min(h.a.e0, h.b.e0), max(h.a.n1, h.b.n1),
                max(h.a.e1, h.b.e1))
    return (h.n - h.radius, h.e - h.radius, h.n + h.radius, h.e + h.radius)


hole = st.one_of(
    st.builds(lambda n, e, dn, de: RectHole(n, e, n + dn, e + de),
              st.floats(5, 80), st.floats(5, 100), st.floats(8, 30), st.floats(8, 30)),
    st.builds(lambda n, e, a, b, t: LShape(RectHole(n, e, n + a, e + t),
                                           RectHole(n, e, n + t, e + b)),
              st.floats(5, 70), st.floats(5, 90), st.floats(15, 40), st.floats(15, 40),
              st.floats(8, 14)),
    st.builds(Disc, st.floats(15, 105), st.floats(15, 125), st.floats(6, 15)),
)


@examples(40, suppress=SURVEYS)
@given(bed=beds, holes=st.lists(hole, max_size=3), skip=st.sampled_from([(), (1,), (3,)]),
       noise=st.floats(0.02, 0.1), seed=st.integers(0, 2**16))
def test_gaps_match_the_holes_within_a_cell(bed, holes, skip, noise, seed):
    # Holes apart by two cells at least: overlapping ones can enclose a covered island, which
    # a gap's outline (all a report gives) cannot tell from the gap.
    boxes = [extent(h) for h in holes]
    assume(all(a[2] + 2 * CELL < b[0] or b[2] + 2 * CELL < a[0] or a[3] + 2 * CELL < b[1]
               or b[3] + 2 * CELL < a[1] for i, a in enumerate(boxes) for b in boxes[i + 1:]))
    plan = replace(PLAN, noise_m=noise, skip_lanes=skip)
    cloud = survey(plan, bed, holes=holes, seed=seed)
    result = detect(cloud.soundings, cloud.area)
    check_gaps(cloud, result, np.asarray(cloud.area))
    if not holes and not skip:
        assert result.gaps == []


def test_a_skipped_lane_leaves_one_gap_along_it():
    """At 12 m altitude the swaths are 42 m wide: without the middle lane, 28 m go unseen."""
    plan = replace(PLAN, skip_lanes=(2,), noise_m=0.05)
    cloud = survey(plan, seabed(20.0, (0.0, 0.0), []), seed=8)
    result = detect(cloud.soundings, cloud.area)
    check_gaps(cloud, result, np.asarray(cloud.area))
    assert len(result.gaps) == 1
    poly = np.asarray(result.gaps[0].polygon)
    assert poly[:, 0].min() == pytest.approx(0.0) and poly[:, 0].max() == pytest.approx(120.0)
    assert 55.0 <= poly[:, 1].min() and poly[:, 1].max() <= 85.0


def test_nothing_outside_a_non_rectangular_area_counts():
    """A pentagon inside the flown rectangle; the survey misses the ground east of e = 100."""
    area = np.array([(0.0, 0.0), (0.0, 130.0), (60.0, 130.0), (120.0, 70.0), (120.0, 0.0)])
    plan = replace(PLAN, lanes_e=(0.0, 35.0, 70.0))
    bed = seabed(26.0, (0.01, 0.0), [])
    cloud = survey(plan, bed, holes=[Disc(40.0, 40.0, 12.0)], seed=5)
    result = detect(cloud.soundings, area)
    check_gaps(cloud, result, area)
    assert len(result.gaps) == 2  # the disc, and the unflown strip along the east side


def test_gap_outlines_follow_cell_edges_and_four_connectivity():
    counts = np.ones((7, 8), dtype=int)
    counts[1:4, 1:4] = 0  # a ring of 8 cells around a covered one
    counts[2, 2] = 5
    counts[5, 5] = 0  # two cells touching only at a corner: two regions
    counts[6, 6] = 0
    inside = np.ones_like(counts, dtype=bool)
    gaps = find_gaps(counts, inside, 1, (100.0, 200.0), 2.0)
    assert [g.cells for g in gaps] == [8, 1, 1]
    ring = np.asarray(gaps[0].polygon_ne_m)
    assert gaps[0].area_m2 == 32.0
    # The outer boundary only, counter-clockwise, corners only.
    assert sorted(map(tuple, ring)) == sorted([(102.0, 202.0), (108.0, 202.0), (108.0, 208.0),
                                               (102.0, 208.0)])
    assert shoelace(ring) == pytest.approx(36.0)
    # The covered cell inside is its hole, clockwise.
    (hole,) = gaps[0].holes_ne_m
    assert sorted(hole) == [(104.0, 204.0), (104.0, 206.0), (106.0, 204.0), (106.0, 206.0)]
    assert shoelace(hole) == pytest.approx(-4.0)
    assert all(g.holes_ne_m == () for g in gaps[1:])
    singles = sorted(tuple(np.asarray(g.polygon_ne_m).min(axis=0)) for g in gaps[1:])
    assert singles == [(110.0, 210.0), (112.0, 212.0)]
    # A region that meets itself at a corner, around a covered cell: the outline goes round
    # the outside and does not cross itself there.
    counts = np.ones((6, 6), dtype=int)
    for i, j in [(2, 2), (2, 1), (3, 1), (4, 1), (4, 2), (4, 3), (3, 3)]:
        counts[i, j] = 0
    gaps = find_gaps(counts, inside[:6, :6], 1, (0.0, 0.0), 1.0)
    assert [g.cells for g in gaps] == [7]
    poly = np.asarray(gaps[0].polygon_ne_m)
    assert shapely.LinearRing(poly).is_simple
    assert shoelace(poly) == pytest.approx(8.0)  # its 7 cells and the covered one
    # The covered one is a hole that touches the outline at that corner: still valid.
    (hole,) = gaps[0].holes_ne_m
    assert sorted(hole) == [(3.0, 2.0), (3.0, 3.0), (4.0, 2.0), (4.0, 3.0)]
    assert shapely.Polygon(poly, [hole]).is_valid
    # min_soundings: cells with fewer soundings than that are gaps; outside cells never.
    counts = np.array([[0, 1, 2], [3, 0, 9]])
    gaps = find_gaps(counts, np.array([[True, True, True], [True, False, True]]), 3, (0, 0), 1)
    assert sorted(g.cells for g in gaps) == [3]


@settings(max_examples=300, deadline=None)
@given(rows=st.integers(1, 12), cols=st.integers(1, 12), sparse=st.floats(0.2, 0.9),
       outside=st.floats(0.0, 0.2), cell=st.sampled_from([0.5, 2.0, 5.0]),
       origin=st.tuples(st.integers(-1000, 1000), st.integers(-1000, 1000)),
       seed=st.integers(0, 2**16))
def test_gap_polygons_are_the_four_connected_regions_cell_for_cell(rows, cols, sparse, outside,
                                                                   cell, origin, seed):
    rng = np.random.default_rng(seed)
    counts = np.where(rng.random((rows, cols)) < sparse, 0, 3)
    inside = rng.random((rows, cols)) >= outside
    gaps = find_gaps(counts, inside, 1, origin, cell)
    mask = inside & (counts < 1)
    labels, n = ndimage.label(mask, structure=[[0, 1, 0], [1, 1, 1], [0, 1, 0]])
    assert len(gaps) == n
    assert sum(g.cells for g in gaps) == mask.sum()
    assert [g.cells for g in gaps] == sorted((g.cells for g in gaps), reverse=True)
    cn, ce = np.meshgrid(origin[0] + (np.arange(rows) + 0.5) * cell,
                         origin[1] + (np.arange(cols) + 0.5) * cell, indexing="ij")
    claimed = np.zeros_like(mask)
    for g in gaps:
        outer = np.asarray(g.polygon_ne_m)
        polygon = shapely.Polygon(outer, g.holes_ne_m)
        assert polygon.is_valid, shapely.is_valid_reason(polygon)
        # Outline counter-clockwise, holes clockwise; together exactly the region's cells.
        assert shoelace(outer) > 0 and all(shoelace(h) < 0 for h in g.holes_ne_m)
        assert g.area_m2 == g.cells * cell**2
        assert shoelace(outer) + sum(map(shoelace, g.holes_ne_m)) == pytest.approx(g.area_m2)
        for ring in (outer, *map(np.asarray, g.holes_ne_m)):
            steps = (ring - origin) / cell
            assert np.allclose(steps, np.round(steps), atol=1e-9)  # on the cell lattice
            a, b = np.roll(ring, -1, axis=0) - ring, ring - np.roll(ring, 1, axis=0)
            assert (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] != 0).all()  # corners only
        # The cells whose centres it holds: one 4-connected region, all of it, and nothing
        # of the covered islands it closes off (its holes).
        holds = shapely.contains_xy(polygon, cn, ce)
        (lab,) = np.unique(labels[holds])
        assert lab > 0 and (holds == (labels == lab)).all()
        assert not claimed[holds].any()
        claimed |= holds
        # The outline alone encloses the region and every cell it cuts off from the outside.
        filled = ndimage.binary_fill_holes(np.pad(labels == lab, 1))
        assert shoelace(outer) == pytest.approx(filled.sum() * cell**2)
    assert (claimed == mask).all()


# -- boxes --------------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(length=st.floats(0.5, 30), ratio=st.floats(0.05, 0.95), yaw=st.floats(0, 180),
       cn=st.floats(-1e3, 1e3), ce=st.floats(-1e3, 1e3), seed=st.integers(0, 2**16))
def test_the_minimum_area_rectangle_recovers_a_sampled_rectangle(length, ratio, yaw, cn, ce,
                                                                 seed):
    width = length * ratio
    rng = np.random.default_rng(seed)
    y = np.radians(yaw)
    u = np.array([np.cos(y), np.sin(y)])
    v = np.array([-np.sin(y), np.cos(y)])
    corners = np.array([[a * length / 2, b * width / 2] for a in (-1, 1) for b in (-1, 1)])
    inner = rng.uniform(-0.5, 0.5, (50, 2)) * [length, width]
    local = np.vstack([corners, inner])
    pts = np.array([cn, ce]) + local[:, :1] * u + local[:, 1:] * v
    rect = min_area_rect(pts)
    got_l, got_w, got_yaw = rect_size_yaw(rect)
    assert got_l == pytest.approx(length, rel=1e-6, abs=1e-6)
    assert got_w == pytest.approx(width, rel=1e-6, abs=1e-6)
    assert rect.centre == pytest.approx([cn, ce], abs=1e-6)
    assert abs((got_yaw - y + np.pi / 2) % np.pi - np.pi / 2) < 1e-6


@settings(max_examples=60, deadline=None)
@given(a=st.floats(0.2, 1.5), b=st.floats(0.2, 1.5), rows=st.integers(4, 12),
       cols=st.integers(4, 12), yaw=st.floats(0, 180), gaps=st.lists(st.floats(0.0, 3.0),
                                                                      min_size=4, max_size=4))
def test_a_side_grows_halfway_to_the_seabed_but_never_past_half_a_step(a, b, rows, cols, yaw,
                                                                       gaps):
    """Soundings on a lattice a apart along one axis and b along the other, with the first
    seabed sounding `gap` beyond the last one on the target at each side: the side moves half
    of whichever is nearer, the seabed or one step of the lattice."""
    y = np.radians(yaw)
    ax = np.array([np.cos(y), np.sin(y)])
    ay = np.array([-np.sin(y), np.cos(y)])
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    local = np.column_stack([(i.ravel() - (rows - 1) / 2) * a, (j.ravel() - (cols - 1) / 2) * b])
    pts = local[:, :1] * ax + local[:, 1:] * ay
    rect = min_area_rect(pts)
    step_u, step_v = sampling_steps(pts, rect)
    # The rectangle's u is the lattice's x or y axis, either way round.
    along_x = abs(rect.u @ ax) > 0.5
    assert (step_u, step_v) == pytest.approx((a, b) if along_x else (b, a), rel=1e-6)
    half_x, half_y = (rows - 1) / 2 * a, (cols - 1) / 2 * b
    out = [half_x + 1e-3 + gaps[0], -(half_x + 1e-3 + gaps[1]),
           half_y + 1e-3 + gaps[2], -(half_y + 1e-3 + gaps[3])]
    lower = np.array([out[0] * ax, out[1] * ax, out[2] * ay, out[3] * ay])
    grown = grow_to_seabed(rect, lower, reach_m=10.0, step_u_m=step_u, step_v_m=step_v)
    want_x = half_x + 0.25 * (min(gaps[0] + 1e-3, a) + min(gaps[1] + 1e-3, a))
    want_y = half_y + 0.25 * (min(gaps[2] + 1e-3, b) + min(gaps[3] + 1e-3, b))
    got = (grown.half_u, grown.half_v) if along_x else (grown.half_v, grown.half_u)
    assert got == pytest.approx((want_x, want_y), abs=1e-6)


def test_points_in_a_line_get_a_rectangle_of_no_width_and_one_point_a_point():
    pts = np.array([[10.0, 20.0], [13.0, 24.0], [11.5, 22.0], [16.0, 28.0]])
    rect = min_area_rect(pts)
    assert rect.centre == pytest.approx([13.0, 24.0])
    assert (rect.half_u, rect.half_v) == pytest.approx((5.0, 0.0))
    assert abs(rect.u @ [0.6, 0.8]) == pytest.approx(1.0)
    assert rect_size_yaw(rect) == pytest.approx((10.0, 0.0, np.arctan2(0.8, 0.6)))
    rect = min_area_rect(np.array([[5.0, -3.0]] * 3))
    assert rect.centre == pytest.approx([5.0, -3.0]) and rect.half_u == rect.half_v == 0.0


# -- the contract -------------------------------------------------------------------------


def test_float32_and_float64_soundings_give_the_same_answer():
    bed = seabed(26.0, (0.01, 0.01), [])
    cloud = survey(PLAN, bed, [BoxTarget(kind="box", center=SLOTS[0], size=(6, 3, 1.5),
                                         yaw=40)], holes=[RectHole(80, 80, 100, 100)], seed=2)
    a = detect(cloud.soundings, cloud.area)
    b = detect(cloud.soundings.astype(np.float64), cloud.area)
    assert a.soundings == b.soundings <= len(cloud.soundings)
    assert np.allclose([t.center for t in a.targets], [t.center for t in b.targets], atol=1e-3)
    assert [g.polygon for g in a.gaps] == [g.polygon for g in b.gaps]
    assert set(a.timings) >= {"own_fit", "neighbours", "candidates", "targets", "gaps", "total"}
    assert all(v >= 0 for v in a.timings.values())


def test_no_soundings_make_the_whole_area_one_gap():
    area = [(0.0, 0.0), (0.0, 20.0), (10.0, 20.0), (10.0, 0.0)]
    result = detect(np.zeros((0, 3)), area)
    assert result.targets == []
    assert result.soundings == 0
    assert [g.area for g in result.gaps] == [200.0]
    assert np.isfinite(result.bathymetry.planes).all()


def test_non_finite_soundings_are_dropped_and_bad_shapes_refused():
    bed = seabed(26.0, (0.0, 0.0), [])
    cloud = survey(PLAN, bed, seed=1)
    clean = detect(cloud.soundings, cloud.area)
    pts = cloud.soundings.copy()
    pts[::1000, 2] = np.nan
    result = detect(pts, cloud.area)
    lo = np.asarray(clean.bathymetry.origin_m)
    hi = lo + np.asarray(clean.bathymetry.shape) * CELL
    bad = pts[::1000, :2]
    in_grid = np.all((bad >= lo) & (bad < hi), axis=1)
    assert result.soundings == clean.soundings - int(in_grid.sum())
    assert result.targets == [] and result.gaps == []
    with pytest.raises(ValueError):
        detect(np.zeros((10, 2)), cloud.area)
    with pytest.raises(ValueError):
        detect(pts, cloud.area, cell=0.0)


def test_only_targets_inside_the_area_count_and_runs_repeat_exactly():
    bed = seabed(26.0, (0.01, 0.0), [])
    objects = [BoxTarget(kind="box", center=SLOTS[0], size=(5, 3, 1), yaw=60),
               BoxTarget(kind="box", center=SLOTS[3], size=(5, 3, 1), yaw=60)]
    cloud = survey(PLAN, bed, objects, seed=4)
    south = [(0.0, 0.0), (0.0, 140.0), (60.0, 140.0), (60.0, 0.0)]
    found = detect(cloud.soundings, south).targets
    assert len(found) == 1
    assert np.hypot(found[0].center[0] - SLOTS[0][0], found[0].center[1] - SLOTS[0][1]) < 1.0
    a = detect(cloud.soundings, cloud.area, seed=3)
    b = detect(cloud.soundings, cloud.area, seed=3)
    assert a.targets == b.targets and len(a.targets) == 2
    assert np.array_equal(a.bathymetry.planes, b.bathymetry.planes)
