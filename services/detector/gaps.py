"""Coverage gaps: cells of the survey area with too few soundings, grouped into regions.

Regions are 4-connected (cells sharing an edge); each comes with its outer boundary traced
along cell edges, counter-clockwise in (north, east), with only its corners kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from schemas.geometry import signed_area

FOUR_CONNECTED = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]])


@dataclass(frozen=True)
class Gap:
    """One connected region of sparse cells."""

    polygon_ne_m: list[tuple[float, float]]  # outer boundary, [[north, east], ...]
    area_m2: float  # cells x cell^2 (cells of enclosed covered islands are not counted)
    cells: int


def find_gaps(
    counts: np.ndarray,
    inside: np.ndarray,
    min_soundings: int,
    origin_ne_m: tuple[float, float],
    cell_m: float,
) -> list[Gap]:
    """Regions of cells inside the area holding fewer than min_soundings soundings.

    counts and inside are (rows, cols) over a grid whose corner is origin_ne_m; largest first.
    """
    mask = inside & (counts < min_soundings)
    labels, n = ndimage.label(mask, structure=FOUR_CONNECTED)
    if n == 0:
        return []
    cells = np.bincount(labels.ravel(), minlength=n + 1)[1:]
    loops = _outer_boundaries(labels, n)
    gaps = []
    for lab in np.argsort(-cells, kind="stable"):
        corners = loops[lab]
        poly = [
            (float(origin_ne_m[0] + x * cell_m), float(origin_ne_m[1] + y * cell_m))
            for x, y in corners
        ]
        gaps.append(Gap(polygon_ne_m=poly, area_m2=float(cells[lab] * cell_m**2),
                        cells=int(cells[lab])))
    return gaps


# Edge directions in (row, col) steps, in counter-clockwise order: "turn right" is -1 (+3).
_STEP = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]])


def _outer_boundaries(labels: np.ndarray, n: int) -> list[np.ndarray]:
    """For each label 1..n, the corners (K, 2) of its outer boundary in vertex (row, col) units.

    Every region cell side that faces another label emits a directed edge with the region on
    its left; chaining edges end to start gives closed loops (the outer one counter-clockwise,
    holes clockwise). Where two cells of one region touch only at a corner (the region being
    connected elsewhere), the chain turns right, across that corner: so no loop visits a vertex
    twice, and the outer outline stays a simple polygon, with the covered cell it closes off
    inside it like any other island.
    """
    rows, cols = labels.shape
    pad = np.pad(labels, 1)
    core = pad[1:-1, 1:-1]
    ii, jj = np.indices((rows, cols))
    # For each direction d: which neighbour must differ, and the edge's start vertex.
    sides = [
        (pad[1:-1, :-2], ii, jj, 0),  # the cell west (col - 1) differs: edge runs +row
        (pad[2:, 1:-1], ii + 1, jj, 1),  # north (row + 1): +col
        (pad[1:-1, 2:], ii + 1, jj + 1, 2),  # east (col + 1): -row
        (pad[:-2, 1:-1], ii, jj + 1, 3),  # south (row - 1): -col
    ]
    lab_l, sx_l, sy_l, d_l = [], [], [], []
    for nb, sx, sy, d in sides:
        m = (core > 0) & (nb != core)
        lab_l.append(core[m])
        sx_l.append(sx[m])
        sy_l.append(sy[m])
        d_l.append(np.full(int(m.sum()), d))
    lab = np.concatenate(lab_l)
    sx, sy, d = np.concatenate(sx_l), np.concatenate(sy_l), np.concatenate(d_l)
    ex, ey = sx + _STEP[d, 0], sy + _STEP[d, 1]

    nv = (rows + 1) * (cols + 1)
    start_key = lab.astype(np.int64) * nv + sx * (cols + 1) + sy
    end_key = lab.astype(np.int64) * nv + ex * (cols + 1) + ey
    order = np.argsort(start_key, kind="stable")
    lab, sx, sy, d, ex, ey = (a[order] for a in (lab, sx, sy, d, ex, ey))
    start_key, end_key = start_key[order], end_key[order]
    lo = np.searchsorted(start_key, end_key, side="left")
    hi = np.searchsorted(start_key, end_key, side="right")
    succ = lo.copy()
    two = np.flatnonzero(hi - lo == 2)
    right = (d[two] + 3) % 4
    succ[two] = np.where(d[lo[two]] == right, lo[two], lo[two] + 1)

    best: list[np.ndarray | None] = [None] * n
    best_area = np.full(n, -np.inf)
    seen = np.zeros(len(lab), dtype=bool)
    for first in range(len(lab)):
        if seen[first]:
            continue
        loop = []
        e = first
        while not seen[e]:
            seen[e] = True
            loop.append(e)
            e = succ[e]
        idx = np.asarray(loop)
        # Keep a vertex only where the direction turns.
        turn = d[idx] != d[np.roll(idx, 1)]
        corners = np.stack([sx[idx][turn], sy[idx][turn]], axis=1)
        area = signed_area(corners.astype(float))
        k = lab[first] - 1
        if area > best_area[k]:
            best_area[k] = area
            best[k] = corners
    return [b if b is not None else np.zeros((0, 2)) for b in best]
