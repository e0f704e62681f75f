"""schemas.geometry against this file's own brute force: random polygons on a small lattice
(where touching, crossing and collinear corners are common and exact arithmetic decides),
random point sets for hulls and strips."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from schemas.geometry import (
    contains,
    convex_hull,
    covers,
    narrowest_direction,
    problem,
    sample_inside,
    shape,
)

# -- the test's own geometry, exact on whole numbers ------------------------------------------


def cross(o, a, b) -> int:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def on_segment(p, a, b) -> bool:
    return (cross(a, b, p) == 0 and min(a[0], b[0]) <= p[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= p[1] <= max(a[1], b[1]))


def segments_meet(a, b, c, d) -> bool:
    d1, d2, d3, d4 = cross(c, d, a), cross(c, d, b), cross(a, b, c), cross(a, b, d)
    if ((d1 > 0) != (d2 > 0) and d1 != 0 and d2 != 0
            and (d3 > 0) != (d4 > 0) and d3 != 0 and d4 != 0):
        return True
    return on_segment(a, c, d) or on_segment(b, c, d) or on_segment(c, a, b) or on_segment(d, a, b)


def brute_problem(corners: list[tuple[int, int]]) -> str | tuple[int, int] | None:
    """'repeat', 'line', the first pair of non-neighbouring edges that meet, or None."""
    k = len(corners)
    if any(corners[i] == corners[(i + 1) % k] for i in range(k)):
        return "repeat"
    if all(cross(corners[0], corners[1], p) == 0 for p in corners) and all(
            cross(corners[0], p, q) == 0 for p in corners for q in corners):
        return "line"
    for i in range(k):
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue
            if segments_meet(corners[i], corners[(i + 1) % k], corners[j], corners[(j + 1) % k]):
                return i, j
    return None


def shoelace(poly) -> float:
    p = np.asarray(poly, float)
    return 0.5 * float(p[:, 0] @ np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) @ p[:, 1])


def even_odd(corners, p) -> bool:
    """Crossing number of a ray towards +north, in fractions (p not on an edge)."""
    inside = False
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        if (a[1] > p[1]) != (b[1] > p[1]):
            n_at = a[0] + Fraction(p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            inside ^= p[0] < n_at
    return inside


lattice_polygons = st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5)), min_size=3,
                            max_size=7)


# -- what makes a bad area ------------------------------------------------------------------


@settings(max_examples=600, deadline=None)
@given(corners=lattice_polygons)
def test_a_polygon_is_refused_exactly_when_brute_force_finds_it_bad(corners):
    got = problem(corners)
    want = brute_problem(corners)
    if want is None:
        assert got is None
        # and then Shapely's area is the shoelace formula's
        assert shape(corners).area == pytest.approx(abs(shoelace(corners)))
    elif want == "repeat":
        assert got is not None and got.startswith("repeats")
    elif want == "line":
        assert got == "has no surface (its corners are in a line)"
    else:
        i, j = want
        assert got is not None and got.startswith(f"crosses itself (edges {i} and {j} meet at [")
        # the place named is on both edges, to the six figures it is written with
        n, e = (float(v) for v in got.split("[")[1].rstrip("])").split(","))
        k = len(corners)
        for m in (i, j):
            seg = shapely.LineString([corners[m], corners[(m + 1) % k]])
            assert seg.distance(shapely.Point(n, e)) < 1e-5


def test_the_messages_name_the_corners():
    assert problem([(0, 0), (0, 300), (0, 300), (200, 0)]) == (
        "repeats corner 1 [0, 300] as corner 2")
    assert problem([(0, 0), (0, 3), (2, 0), (0, 0)]).startswith("repeats its first corner [0, 0]")
    assert problem([(0, 0), (10, 10), (0, 10), (10, 0)]) == (
        "crosses itself (edges 0 and 2 meet at [5, 5])")
    assert problem([(0, 0), (0, 300), (100, 300), (100, 100), (250, 100), (250, 0)]) is None


# -- points in polygons ---------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(corners=lattice_polygons)
def test_contains_and_covers_agree_with_even_odd_and_differ_on_the_edges(corners):
    if brute_problem(corners) is not None:
        return
    k = len(corners)
    # Half-metre lattice, doubled to whole numbers for the exact tests.
    pts = [(a, b) for a in range(-1, 12) for b in range(-1, 12)]
    twice = [(2 * n, 2 * e) for n, e in corners]
    on_edge = np.array([any(on_segment(p, twice[m], twice[(m + 1) % k]) for m in range(k))
                        for p in pts])
    inner = np.array([not edge and even_odd(twice, p) for p, edge in zip(pts, on_edge,
                                                                         strict=True)])
    n, e = np.array(pts, float).T / 2
    poly = np.asarray(corners, float)
    assert (contains(poly, n, e) == inner).all()
    assert (covers(poly, n, e) == (inner | on_edge)).all()
    # the same answers from a prepared shape, and on arrays of any shape
    prepared = shape(poly)
    assert (contains(prepared, n.reshape(13, 13), e.reshape(13, 13)) == inner.reshape(13, 13)
            ).all()


def test_sample_inside_takes_the_edges_and_the_corners():
    rect = np.array([(0.0, 0.0), (0.0, 20.0), (10.0, 20.0), (10.0, 0.0)])
    pts = sample_inside(rect, 3.0)
    # 5 x 8 grid points over the box, every one in or on the rectangle, then its corners again
    assert len(pts) == 4 + 5 * 8
    assert (pts[:4] == rect).all()
    tri = np.array([(0.0, 0.0), (5.0, 20.0), (-3.0, 8.0)])
    pts = sample_inside(tri, 1.0)
    assert covers(tri, pts[:, 0], pts[:, 1]).all()
    assert len(pts) > 4 + 0.5 * shoelace(tri)  # about one a square metre, and more


# -- hulls and strips -----------------------------------------------------------------------

point_sets = hnp.arrays(np.float64, st.tuples(st.integers(1, 40), st.just(2)),
                        elements=st.floats(-100, 100, allow_nan=False, width=32))


@settings(max_examples=300, deadline=None)
@given(pts=hnp.arrays(np.int64, st.tuples(st.integers(1, 30), st.just(2)),
                      elements=st.integers(-6, 6)))
def test_the_convex_hull_is_counter_clockwise_from_its_lowest_corner_and_holds_every_point(pts):
    hull = convex_hull(pts.astype(float)).astype(np.int64)  # whole numbers: exact tests
    assert all(any((h == p).all() for p in pts) for h in hull)  # corners are input points
    assert tuple(hull[0]) == min(map(tuple, pts))
    if len(hull) < 3:  # one point, or the two ends of a line through them all
        assert tuple(hull[-1]) == max(map(tuple, pts))
        assert all(cross(hull[0], hull[-1], p) == 0 for p in pts)
        return
    nxt = np.roll(hull, -1, axis=0)
    turn = [cross(a, b, c) for a, b, c in zip(hull, nxt, np.roll(hull, -2, axis=0),
                                              strict=True)]
    assert min(turn) > 0  # strictly convex, counter-clockwise: no corner on a straight run
    for a, b in zip(hull, nxt, strict=True):
        assert min(cross(a, b, p) for p in pts) >= 0  # every point on the inner side


@settings(max_examples=200, deadline=None)
@given(pts=point_sets)
def test_no_direction_gives_a_narrower_strip(pts):
    d, w = narrowest_direction(pts)
    assert np.linalg.norm(d) == pytest.approx(1.0)
    across = pts @ np.array([-d[1], d[0]])
    assert np.ptp(across) == pytest.approx(w, abs=1e-9)
    angles = np.linspace(0.0, math.pi, 3600, endpoint=False)
    widths = np.ptp(pts @ np.stack([np.cos(angles), np.sin(angles)]), axis=0)
    assert w <= widths.min() + 1e-9
