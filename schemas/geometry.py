"""Small pure polygon helpers shared by the scenario checks, the simulator and the detector.

Polygons are (K, 2) sequences of [north, east]; the closing edge is implied.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def as_polygon(points: Sequence[Sequence[float]]) -> np.ndarray:
    poly = np.asarray(points, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2:
        raise ValueError("a polygon is a list of [north, east] corners")
    return poly


def signed_area(poly: np.ndarray) -> float:
    """Shoelace area, positive when the corners run counter-clockwise in (north, east)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _segments_cross(p1, p2, q1, q2) -> bool:
    """Proper or touching intersection of segments p1p2 and q1q2."""

    def orient(a, b, c) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_segment(a, b, c) -> bool:
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(
            a[1], b[1]
        )

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True
    return (
        (d1 == 0 and on_segment(q1, q2, p1))
        or (d2 == 0 and on_segment(q1, q2, p2))
        or (d3 == 0 and on_segment(p1, p2, q1))
        or (d4 == 0 and on_segment(p1, p2, q2))
    )


def self_intersection(poly: np.ndarray) -> tuple[int, int] | None:
    """The first pair of non-adjacent edges that meet, or None for a simple polygon."""
    k = len(poly)
    for i in range(k):
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue  # neighbours share a corner
            if _segments_cross(poly[i], poly[(i + 1) % k], poly[j], poly[(j + 1) % k]):
                return i, j
    return None


def contains(poly: np.ndarray, north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test, vectorised over the points."""
    n = np.asarray(north, float)
    e = np.asarray(east, float)
    inside = np.zeros(np.broadcast(n, e).shape, dtype=bool)
    k = len(poly)
    for i in range(k):
        (n1, e1), (n2, e2) = poly[i], poly[(i + 1) % k]
        crosses = (e1 > e) != (e2 > e)
        with np.errstate(divide="ignore", invalid="ignore"):
            n_at = n1 + (e - e1) * (n2 - n1) / (e2 - e1)
        inside ^= crosses & (n < n_at)
    return inside


def sample_inside(poly: np.ndarray, spacing_m: float) -> np.ndarray:
    """Grid points (M, 2) inside the polygon, plus its corners, no more than spacing_m apart."""
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    steps = np.maximum(np.ceil((hi - lo) / spacing_m).astype(int) + 1, 2)
    gn, ge = np.meshgrid(np.linspace(lo[0], hi[0], steps[0]), np.linspace(lo[1], hi[1], steps[1]))
    gn, ge = gn.ravel(), ge.ravel()
    keep = contains(poly, gn, ge)
    return np.vstack([poly, np.column_stack([gn[keep], ge[keep]])])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Corners (H, 2) of the convex hull, counter-clockwise (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=float), axis=0)
    if len(pts) < 3:
        return pts

    def turn(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    def half(seq: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in seq:
            while len(chain) >= 2 and turn(chain[-2], chain[-1], p) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def narrowest_direction(points: np.ndarray) -> tuple[np.ndarray, float]:
    """(unit vector u, width): the direction along which the points' extent across, the
    width, is smallest. The narrowest strip has a side on a hull edge, so only those are
    tried."""
    hull = convex_hull(points)
    if len(hull) < 3:
        d = hull[-1] - hull[0] if len(hull) == 2 else np.array([1.0, 0.0])
        n = float(np.linalg.norm(d))
        return (d / n if n > 0 else np.array([1.0, 0.0])), 0.0
    edges = np.roll(hull, -1, axis=0) - hull
    dirs = edges / np.linalg.norm(edges, axis=1)[:, None]
    across = np.column_stack([-dirs[:, 1], dirs[:, 0]])
    proj = hull @ across.T
    widths = proj.max(axis=0) - proj.min(axis=0)
    k = int(np.argmin(widths))
    return dirs[k], float(widths[k])
