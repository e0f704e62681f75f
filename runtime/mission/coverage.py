"""Coverage of the survey area by soundings, on a grid of square cells.

A cell counts when its centre lies inside the area; it is covered once it holds at least
`min_soundings` soundings. Soundings are binned as they come, so millions cost no memory.
"""

from __future__ import annotations

import numpy as np

from schemas.geometry import as_polygon, contains


class CoverageGrid:
    def __init__(self, area: list[tuple[float, float]], cell_m: float, min_soundings: int) -> None:
        poly = as_polygon(area)
        self.cell_m = cell_m
        self.min_soundings = min_soundings
        self.origin = poly.min(axis=0)
        self.shape = tuple(int(n) for n in np.ceil((poly.max(axis=0) - self.origin) / cell_m))
        i, j = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij")
        self.centers_n = self.origin[0] + (i + 0.5) * cell_m
        self.centers_e = self.origin[1] + (j + 0.5) * cell_m
        self.inside = contains(poly, self.centers_n, self.centers_e)
        self.counts = np.zeros(self.shape, dtype=np.int64)

    def add(self, soundings: np.ndarray) -> None:
        if len(soundings) == 0:
            return
        ij = np.floor((np.asarray(soundings)[:, :2] - self.origin) / self.cell_m).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 1] >= 0) & (ij[:, 0] < self.shape[0]) & (
            ij[:, 1] < self.shape[1])
        np.add.at(self.counts.reshape(-1), ij[ok, 0] * self.shape[1] + ij[ok, 1], 1)

    @property
    def covered(self) -> np.ndarray:
        return (self.counts >= self.min_soundings) & self.inside

    def percent(self) -> float:
        cells = int(self.inside.sum())
        return 100.0 * int(self.covered.sum()) / cells if cells else 100.0
