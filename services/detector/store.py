"""Every sounding of the mission, kept by cell in arrival order (float64: 24 bytes each, a
few hundred MB for a day's survey), for detection as it goes.

Soundings come in batches (a few pings each); each batch is sorted by cell into a segment, and
segments of similar size are merged, as a log-structured merge tree does, so that a million
soundings sit in about twenty segments and each is copied about log2(batches) times in all.
The soundings of any set of cells are gathered from every segment in arrival order, and each
keeps its arrival number (the count of soundings added before it), which tells the passes over
a cell apart: the next pass comes a lane or more of soundings later.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.detector.planes import Binned, Grid, bin_soundings, cell_ids, concat_ranges


@dataclass
class _Segment:
    points: np.ndarray  # (n, 3) float64, sorted by cell, arrival order within a cell
    arrival: np.ndarray  # (n,) int64: each sounding's arrival number
    counts: np.ndarray  # (cells,) per cell
    starts: np.ndarray  # (cells,) first index of each cell

    @classmethod
    def of(cls, grid: Grid, points: np.ndarray, arrival: np.ndarray,
           cells: np.ndarray) -> _Segment:
        perm = np.argsort(cells, kind="stable")
        counts = np.bincount(cells, minlength=grid.size)
        return cls(points[perm], arrival[perm], counts,
                   np.concatenate(([0], np.cumsum(counts)[:-1])))

    def cells(self) -> np.ndarray:
        return np.repeat(np.arange(len(self.counts)), self.counts)


class CellStore:
    """The soundings inside a grid, by cell; `add` says which cells got new ones."""

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self.segments: list[_Segment] = []
        self.counts = np.zeros(grid.size, dtype=np.int64)
        self.arrived = 0  # soundings offered to `add` so far, kept or not

    def __len__(self) -> int:
        return int(self.counts.sum())

    def add(self, soundings: np.ndarray) -> np.ndarray:
        """Keep the finite soundings (N, 3) that fall inside the grid; the sorted ids of the
        cells they fell in."""
        pts = np.asarray(soundings, dtype=np.float64).reshape(-1, 3)
        arrival = self.arrived + np.arange(len(pts), dtype=np.int64)
        self.arrived += len(pts)
        finite = np.isfinite(pts).all(axis=1)
        pts, arrival = pts[finite], arrival[finite]
        g = self.grid
        cells = cell_ids(g, pts)
        inside = cells < g.size
        if not inside.any():
            return np.zeros(0, dtype=np.int64)
        cells = cells[inside]
        self.segments.append(_Segment.of(g, pts[inside], arrival[inside], cells))
        self.counts += self.segments[-1].counts
        # Merge while the newest segment is at least half the size of the one before it.
        while (len(self.segments) > 1 and
               2 * len(self.segments[-1].points) >= len(self.segments[-2].points)):
            old, new = self.segments[-2], self.segments.pop()
            self.segments[-1] = _Segment.of(g, np.concatenate([old.points, new.points]),
                                            np.concatenate([old.arrival, new.arrival]),
                                            np.concatenate([old.cells(), new.cells()]))
        return np.unique(cells)

    def gather(self, cells: np.ndarray) -> tuple[Binned, np.ndarray]:
        """The soundings of the listed cells, binned over the whole grid (other cells empty),
        and their points (n, 3) in the binned order."""
        b, pts, _ = self._gather(cells, False)
        return b, pts

    def gather_arrivals(self, cells: np.ndarray) -> tuple[Binned, np.ndarray, np.ndarray]:
        """As `gather`, and each sounding's arrival number (n,) in the same order."""
        b, pts, arrival = self._gather(cells, True)
        return b, pts, arrival

    def _gather(self, cells: np.ndarray,
                arrivals: bool) -> tuple[Binned, np.ndarray, np.ndarray]:
        cells = np.asarray(cells, dtype=np.int64)
        parts, keys, when = [], [], []
        for seg in self.segments:
            take = concat_ranges(seg.starts[cells], seg.counts[cells])
            parts.append(seg.points[take])
            keys.append(np.repeat(cells, seg.counts[cells]))
            if arrivals:
                when.append(seg.arrival[take])
        arrival = np.zeros(0, dtype=np.int64)
        if parts:
            # Older segments come first, so a stable sort by cell keeps the arrival order.
            order = np.argsort(np.concatenate(keys), kind="stable")
            pts = np.concatenate(parts)[order]
            if arrivals:
                arrival = np.concatenate(when)[order]
        else:
            pts = np.zeros((0, 3))
        return bin_soundings(self.grid, pts), pts, arrival
