"""Coverage gaps: cells of the survey area with too few soundings, grouped into regions.

Regions are 4-connected (cells sharing an edge). Each is the union of its cells (Shapely),
outlined along cell edges with only the corners kept: its outer boundary counter-clockwise in
(north, east), and the covered islands it encloses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage

FOUR_CONNECTED = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]])

NorthEast = tuple[float, float]


@dataclass(frozen=True)
class Gap:
    """One connected region of sparse cells."""

    polygon_ne_m: list[NorthEast]  # outer boundary, [[north, east], ...]
    area_m2: float  # cells x cell^2 (cells of enclosed covered islands are not counted)
    cells: int
    holes_ne_m: tuple[list[NorthEast], ...] = ()  # the covered islands inside, clockwise


def find_gaps(
    counts: np.ndarray,
    inside: np.ndarray,
    min_soundings: int,
    origin_ne_m: tuple[float, float],
    cell_m: float,
) -> list[Gap]:
    """Regions of cells inside the area holding fewer than min_soundings soundings.

    counts and inside are (rows, cols) over a grid whose corner is origin_ne_m; largest first,
    and of the same size in the order of their first cell, row by row.
    """
    mask = inside & (counts < min_soundings)
    labels, n = ndimage.label(mask, structure=FOUR_CONNECTED)
    if n == 0:
        return []
    cells = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    # In cell units the corners are whole numbers, so GEOS works exactly. Cells meeting only
    # at a corner share no interior, so a valid union keeps them apart: its polygons are the
    # 4-connected regions, and where one region meets itself at a corner, the island it closes
    # off is a hole touching the outline, which stays a simple ring.
    ii, jj = np.nonzero(mask)
    union = shapely.coverage_union_all(shapely.box(ii, jj, ii + 1, jj + 1))
    # Only the corners: simplifying by zero drops the points on straight runs, and nothing else,
    # so the (costly) topology check can go. normalize() starts each ring at its lowest corner.
    parts = shapely.normalize(
        shapely.simplify(shapely.get_parts(union), 0.0, preserve_topology=False))
    # A point inside a region lies inside every cell it touches: each names its region.
    where = shapely.get_coordinates(shapely.point_on_surface(parts))
    part_of = np.empty(n, dtype=np.int64)
    part_of[labels[tuple(np.floor(where).astype(np.int64).T)] - 1] = np.arange(len(parts))

    def metres(ring: shapely.LinearRing, ccw: bool) -> list[NorthEast]:
        xy = shapely.get_coordinates(ring)
        xy = xy[:0:-1] if shapely.is_ccw(ring) != ccw else xy[:-1]
        return [(float(origin_ne_m[0] + x * cell_m), float(origin_ne_m[1] + y * cell_m))
                for x, y in xy]

    gaps = []
    for lab in np.argsort(-cells, kind="stable"):
        part = parts[part_of[lab]]
        gaps.append(Gap(polygon_ne_m=metres(part.exterior, True),
                        area_m2=float(cells[lab] * cell_m**2), cells=int(cells[lab]),
                        holes_ne_m=tuple(metres(r, False) for r in part.interiors)))
    return gaps
