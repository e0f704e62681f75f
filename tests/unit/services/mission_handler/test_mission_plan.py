"""The mission handler's pure parts: inspection passes, fill lanes, and their order."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.mission.coverage import CoverageGrid
from schemas.bathymetry import BathymetryModel
from schemas.detection import CoverageGap, DetectedTarget
from schemas.mission import MissionSpec
from services.mission_handler.ordering import order, tour_length
from services.mission_handler.subareas import (
    fill_lanes,
    inspection,
    lead_m,
    line_heading,
    swath_width_m,
)

SPEC = MissionSpec()  # the paper's: survey at 10 m, swath 120 deg, clearance 15 m


def flat(depth: float) -> BathymetryModel:
    planes = np.zeros((40, 40, 3))
    planes[..., 0] = depth
    return BathymetryModel(t_s=0, origin_m=(-200.0, -200.0), cell_m=20.0, planes=planes)


@given(yaw=st.floats(0, math.pi), top=st.floats(20, 90), length=st.floats(1, 30),
       n=st.floats(-100, 100), e=st.floats(-100, 100))
def test_an_inspection_pass_runs_along_the_target_at_the_clearance(yaw, top, length, n, e):
    t = DetectedTarget(id=3, center_m=(n, e), size_m=(length, length / 2, 2.0), yaw_rad=yaw,
                       top_depth_m=top, points=100)
    sub = inspection(t, SPEC)
    ((a, b),) = sub.lines
    assert a[2] == b[2] == pytest.approx(max(top - 15.0, 1.0))
    mid = (np.add(a, b) / 2)[:2]
    assert np.allclose(mid, (n, e))
    assert math.dist(a[:2], b[:2]) == pytest.approx(length + 2 * lead_m(SPEC))
    heading = line_heading((a, b))
    assert abs(math.sin(heading - yaw)) < 1e-9  # along the long axis, either way
    assert sub.label == "inspect:3" and sub.reversed().entry == sub.exit


def lanes_cover(sub, gap_cells: np.ndarray, seabed: float) -> float:
    """Share of the gap's cells that the lanes' swaths reach."""
    half = swath_width_m(seabed - SPEC.survey.depth, SPEC.multibeam.swath) / 2
    best = np.full(len(gap_cells), np.inf)
    for a, b in sub.lines:
        a, b = np.asarray(a[:2]), np.asarray(b[:2])
        d = b - a
        t = np.clip((gap_cells - a) @ d / (d @ d), 0, 1)
        best = np.minimum(best, np.linalg.norm(gap_cells - (a + t[:, None] * d), axis=1))
    return float(np.mean(best <= half))


@settings(max_examples=40, deadline=None)
@given(width=st.floats(10, 400), length=st.floats(20, 400), angle=st.floats(0, math.pi),
       seabed=st.floats(20, 80))
def test_fill_lanes_cover_the_gap_at_the_survey_depth(width, length, angle, seabed):
    c, s = math.cos(angle), math.sin(angle)
    along, across = np.array([c, s]), np.array([-s, c])
    corners = [tuple(float(v) for v in (sa * length / 2 * along + sc * width / 2 * across))
               for sa, sc in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    gap = CoverageGap(id=1, polygon_m=corners, area_m2=width * length, cells=1)
    sub = fill_lanes(gap, SPEC, flat(seabed))
    assert all(p[2] == SPEC.survey.depth for line in sub.lines for p in line)
    grid = np.stack(np.meshgrid(np.linspace(-0.49, 0.49, 25), np.linspace(-0.49, 0.49, 25)), -1)
    cells = grid.reshape(-1, 2) @ np.array([along * length, across * width])
    assert lanes_cover(sub, cells, seabed) == 1.0
    swath = swath_width_m(seabed - SPEC.survey.depth, SPEC.multibeam.swath)
    # no more lanes than the width needs
    assert len(sub.lines) <= math.ceil(width / (0.8 * swath)) + 1
    # lanes alternate direction, so each starts near where the last ended
    for (_, b), (c2, _) in itertools.pairwise(sub.lines):
        assert math.dist(b[:2], c2[:2]) < 1.5 * swath + 1


def test_a_shallower_seabed_under_the_gap_means_narrower_swaths_and_more_lanes():
    gap = CoverageGap(id=0, polygon_m=[(0, 0), (300, 0), (300, 200), (0, 200)], area_m2=6e4,
                      cells=2400)
    deep = fill_lanes(gap, SPEC, flat(80.0))
    shallow = fill_lanes(gap, SPEC, flat(25.0))
    assert len(shallow.lines) > len(deep.lines)


def test_the_order_keeps_targets_first_and_transits_short():
    rng = np.random.default_rng(4)
    targets = [DetectedTarget(id=i, center_m=tuple(rng.uniform(0, 500, 2)), size_m=(10, 5, 2),
                              yaw_rad=float(rng.uniform(0, math.pi)), top_depth_m=40.0,
                              points=50) for i in range(6)]
    gaps = [CoverageGap(id=i, polygon_m=[(x, y), (x + 30, y), (x + 30, y + 20), (x, y + 20)],
                        area_m2=600, cells=24)
            for i, (x, y) in enumerate(rng.uniform(0, 500, (4, 2)))]
    items = [inspection(t, SPEC) for t in targets] + [fill_lanes(g, SPEC, flat(45))
                                                      for g in gaps]
    start = (0.0, 0.0, 10.0)
    slope = 0.3 / 1.5
    tour = order(start, items, slope)
    kinds = [s.kind for s in tour]
    assert kinds == ["inspect"] * 6 + ["fill"] * 4
    assert sorted(s.label for s in tour) == sorted(s.label for s in items)
    length = tour_length(start, tour, slope)
    # against every order of the targets (6! = 720) with each pass's best direction, the
    # heuristic is within a few percent of the best
    best = math.inf
    fills = tour[6:]
    for perm in itertools.permutations(items[:6]):
        total, here = 0.0, start
        for s in perm:
            fwd, back = math.dist(here[:2], s.entry[:2]), math.dist(here[:2], s.exit[:2])
            total += min(fwd, back)
            here = s.exit if fwd <= back else s.entry
        best = min(best, total)
    inspect_part = tour_length(start, tour[:6], slope)
    assert inspect_part <= best * 1.10 + 1e-6
    assert length >= inspect_part and fills


def test_coverage_grid_counts_cells_inside_the_area_only():
    grid = CoverageGrid([(0, 0), (0, 20), (20, 20), (20, 0)], cell_m=5.0, min_soundings=2)
    assert grid.percent() == 0.0
    pts = np.array([[2.5, 2.5, 0], [2.6, 2.4, 0], [12, 12, 0], [50, 50, 0], [-1, 3, 0]])
    grid.add(pts)
    assert grid.covered.sum() == 1  # two soundings in one cell; one alone; two outside
    assert grid.percent() == pytest.approx(100 / 16)
