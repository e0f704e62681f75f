"""The seabed as a grid of planes: made by the detector, read by the planner.

Each cell holds a plane: its depth at the cell centre and its slope. Outside the grid the
nearest edge cell's plane is extended.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from schemas.arrays import Array
from schemas.base import Message


class BathymetryModel(Message):
    """A grid of seabed planes over north (rows) and east (columns)."""

    t_s: float = Field(ge=0, description="mission time it was made, s")
    origin_m: tuple[float, float] = Field(description="[north, east] of the grid's corner, m")
    cell_m: float = Field(gt=0, description="side of a cell, m")
    planes: Array("<f8", None, None, 3) = Field(  # type: ignore[valid-type]
        description="(rows, cols, 3): [depth at centre m, d(depth)/d(north), d(depth)/d(east)]"
    )

    @model_validator(mode="after")
    def _not_empty(self) -> BathymetryModel:
        if self.planes.shape[0] == 0 or self.planes.shape[1] == 0:
            raise ValueError("the plane grid has no cells")
        return self

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.planes.shape[0]), int(self.planes.shape[1])

    def _cell(self, north: np.ndarray, east: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = self.shape
        i = np.clip(np.floor((north - self.origin_m[0]) / self.cell_m), 0, rows - 1).astype(int)
        j = np.clip(np.floor((east - self.origin_m[1]) / self.cell_m), 0, cols - 1).astype(int)
        return i, j

    def depth_at(self, north: float | np.ndarray, east: float | np.ndarray) -> np.ndarray:
        """Seabed depth (m, positive down) at the given points; same shape as the input."""
        n, e = np.broadcast_arrays(np.asarray(north, float), np.asarray(east, float))
        i, j = self._cell(n, e)
        p = self.planes[i, j]
        cn = self.origin_m[0] + (i + 0.5) * self.cell_m
        ce = self.origin_m[1] + (j + 0.5) * self.cell_m
        return p[..., 0] + p[..., 1] * (n - cn) + p[..., 2] * (e - ce)

    def slope_at(self, north: float | np.ndarray, east: float | np.ndarray) -> np.ndarray:
        """[d(depth)/d(north), d(depth)/d(east)] at the given points, shape (..., 2)."""
        n, e = np.broadcast_arrays(np.asarray(north, float), np.asarray(east, float))
        i, j = self._cell(n, e)
        return self.planes[i, j, 1:3]
