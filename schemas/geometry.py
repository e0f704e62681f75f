"""Polygon helpers shared by the scenario checks, the simulator, the planner and the detector,
on Shapely (GEOS): its predicates are exact, and they take whole arrays of points at once.

Polygons are (K, 2) sequences of [north, east]; the closing edge is implied. Shapes are built
with x = north and y = east, so counter-clockwise means counter-clockwise in (north, east).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely

# Below this (m^2) an area has no surface to survey.
MIN_AREA_M2 = 1e-6

Polygonal = Sequence[Sequence[float]] | np.ndarray | shapely.Polygon


def as_polygon(points: Sequence[Sequence[float]]) -> np.ndarray:
    poly = np.asarray(points, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2:
        raise ValueError("a polygon is a list of [north, east] corners")
    return poly


def shape(poly: Sequence[Sequence[float]] | np.ndarray) -> shapely.Polygon:
    """The polygon as a prepared Shapely polygon, for testing many points against it."""
    out = shapely.Polygon(as_polygon(poly))
    shapely.prepare(out)
    return out


def _shape(poly: Polygonal) -> shapely.Polygon:
    return poly if isinstance(poly, shapely.Polygon) else shape(poly)


def contains(poly: Polygonal, north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """Per point: strictly inside (a point on an edge is not), vectorised over the points."""
    return shapely.contains_xy(_shape(poly), np.asarray(north, float), np.asarray(east, float))


def covers(poly: Polygonal, north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """Per point: inside or on an edge, vectorised over the points."""
    return shapely.intersects_xy(_shape(poly), np.asarray(north, float), np.asarray(east, float))


def problem(points: Sequence[Sequence[float]]) -> str | None:
    """Why the corners do not make a simple polygon with a surface, as a phrase to follow the
    field's name ("crosses itself ..."); None when they do. Needs three corners or more."""
    poly = as_polygon(points)
    k = len(poly)
    # GEOS quietly drops a repeated corner, but the lanes and the planner's half-planes are
    # cut from each edge, and a closed ring's last edge has no length.
    same = np.flatnonzero((poly == np.roll(poly, -1, axis=0)).all(axis=1))
    if len(same):
        i = int(same[0])
        at = f"[{poly[i, 0]:g}, {poly[i, 1]:g}]"
        if i == k - 1:
            return f"repeats its first corner {at} at the end (the last edge is implied)"
        return f"repeats corner {i} {at} as corner {i + 1}"
    ring = shapely.Polygon(poly)
    if shapely.convex_hull(ring).area < MIN_AREA_M2:
        return "has no surface (its corners are in a line)"
    if ring.is_valid:
        return None
    edges = shapely.linestrings(np.stack([poly, np.roll(poly, -1, axis=0)], axis=1))
    i, j = shapely.STRtree(edges).query(edges, predicate="intersects")
    # Neighbouring edges share a corner; only the rest meeting makes the outline cross.
    apart = (j > i) & ((j - i) % k != 1) & ((i - j) % k != 1)
    if not apart.any():  # something else GEOS objects to: say it in its words
        return f"is not a simple polygon ({shapely.is_valid_reason(ring)})"
    first = np.lexsort((j[apart], i[apart]))[0]
    a, b = int(i[apart][first]), int(j[apart][first])
    n, e = shapely.get_coordinates(shapely.intersection(edges[a], edges[b]))[0]
    return f"crosses itself (edges {a} and {b} meet at [{n:g}, {e:g}])"


def sample_inside(poly: np.ndarray, spacing_m: float) -> np.ndarray:
    """Grid points (M, 2) in the polygon or on its edges, plus its corners, no more than
    spacing_m apart."""
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    steps = np.maximum(np.ceil((hi - lo) / spacing_m).astype(int) + 1, 2)
    gn, ge = np.meshgrid(np.linspace(lo[0], hi[0], steps[0]), np.linspace(lo[1], hi[1], steps[1]))
    gn, ge = gn.ravel(), ge.ravel()
    keep = covers(poly, gn, ge)
    return np.vstack([poly, np.column_stack([gn[keep], ge[keep]])])


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Corners (H, 2) of the convex hull, counter-clockwise from the lowest (north, then east)
    corner, none on a straight run; the distinct points in that order when fewer than three
    are not in a line."""
    pts = np.asarray(points, dtype=float)
    hull = shapely.normalize(shapely.convex_hull(shapely.multipoints(pts)))
    if isinstance(hull, shapely.Polygon):
        # normalize() starts the ring at its lowest corner, clockwise: reversed, counter-
        # clockwise from the same corner.
        return shapely.get_coordinates(hull.exterior)[:0:-1]
    return np.unique(shapely.get_coordinates(hull), axis=0)


def narrowest_direction(points: np.ndarray) -> tuple[np.ndarray, float]:
    """(unit vector u, width): the direction along which the points' extent across, the
    width, is smallest. The narrowest strip has a side on a hull edge, so only those are
    tried, all at once."""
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
