"""Where the vehicle may be: depth limits, altitude over a seabed model (or none), yawed boxes
inflated by a margin, and an optional area polygon. Vectorised over points (M, 3) of
[north, east, depth]; the same checks serve the search, the smoother and its post-check.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from schemas.bathymetry import BathymetryModel
from schemas.geometry import as_polygon, covers, shape
from schemas.planning import Obstacle


@dataclass(frozen=True)
class InflatedBox:
    """An obstacle inflated by the margin: half extents along and across its yaw, depth span."""

    north_m: float
    east_m: float
    cos_yaw: float
    sin_yaw: float
    half_length_m: float
    half_width_m: float
    top_m: float
    bottom_m: float

    @classmethod
    def from_obstacle(cls, ob: Obstacle, margin_m: float) -> InflatedBox:
        return cls(ob.center_m[0], ob.center_m[1], math.cos(ob.yaw_rad), math.sin(ob.yaw_rad),
                   0.5 * ob.size_m[0] + margin_m, 0.5 * ob.size_m[1] + margin_m,
                   ob.top_depth_m - margin_m, ob.bottom_depth_m + margin_m)

    def local(self, north: np.ndarray, east: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates along and across the box's long axis (yaw clockwise from north)."""
        dn, de = north - self.north_m, east - self.east_m
        return dn * self.cos_yaw + de * self.sin_yaw, -dn * self.sin_yaw + de * self.cos_yaw

    def inside(self, pts: np.ndarray) -> np.ndarray:
        a, b = self.local(pts[:, 0], pts[:, 1])
        return ((np.abs(a) <= self.half_length_m) & (np.abs(b) <= self.half_width_m)
                & (pts[:, 2] >= self.top_m) & (pts[:, 2] <= self.bottom_m))

    def distance(self, pts: np.ndarray) -> np.ndarray:
        """Euclidean distance from each point to the box (0 inside)."""
        a, b = self.local(pts[:, 0], pts[:, 1])
        da = np.maximum(np.abs(a) - self.half_length_m, 0.0)
        db = np.maximum(np.abs(b) - self.half_width_m, 0.0)
        dz = np.maximum(np.maximum(self.top_m - pts[:, 2], pts[:, 2] - self.bottom_m), 0.0)
        return np.sqrt(da * da + db * db + dz * dz)


class Validity:
    """Checks points against every limit of where the vehicle may be."""

    def __init__(self, *, min_depth_m: float = 0.0, max_depth_m: float = math.inf,
                 min_altitude_m: float = 0.0, seabed: BathymetryModel | None = None,
                 obstacles: Sequence[Obstacle] = (), margin_m: float = 2.0,
                 area: Sequence[Sequence[float]] | np.ndarray | None = None) -> None:
        self.min_depth_m = float(min_depth_m)
        self.max_depth_m = float(max_depth_m)
        self.min_altitude_m = float(min_altitude_m)
        self.seabed = seabed
        self.obstacles = tuple(obstacles)
        self.margin_m = float(margin_m)
        self.boxes = tuple(InflatedBox.from_obstacle(ob, self.margin_m) for ob in self.obstacles)
        self.area = None if area is None else as_polygon(area)
        # Prepared once: the search tests a few points at a time, thousands of times.
        self._area = None if self.area is None else shape(self.area)

    def seabed_depth(self, north: np.ndarray, east: np.ndarray) -> np.ndarray:
        """Seabed depth at the points; +inf without a seabed model."""
        if self.seabed is None:
            return np.full(np.shape(north), np.inf)
        return self.seabed.depth_at(north, east)

    def problems(self, pts: np.ndarray) -> list[str]:
        """The limits any of the points break, as short phrases (empty when all are valid)."""
        pts = np.atleast_2d(np.asarray(pts, float))
        found = []
        z = pts[:, 2]
        if np.any(z < self.min_depth_m):
            found.append(f"shallower than {self.min_depth_m:g} m")
        if np.any(z > self.max_depth_m):
            found.append(f"deeper than {self.max_depth_m:g} m")
        if self.seabed is not None:
            altitude = self.seabed.depth_at(pts[:, 0], pts[:, 1]) - z
            if np.any(altitude < self.min_altitude_m):
                found.append(f"altitude below {self.min_altitude_m:g} m")
        for i, box in enumerate(self.boxes):
            if np.any(box.inside(pts)):
                found.append(f"inside obstacle {i}")
        if self._area is not None and not np.all(covers(self._area, pts[:, 0], pts[:, 1])):
            found.append("outside the area")
        return found

    def valid_points(self, pts: np.ndarray) -> np.ndarray:
        """Per point: True where every limit holds."""
        pts = np.atleast_2d(np.asarray(pts, float))
        z = pts[:, 2]
        ok = (z >= self.min_depth_m) & (z <= self.max_depth_m)
        if self.seabed is not None:
            ok &= self.seabed.depth_at(pts[:, 0], pts[:, 1]) - z >= self.min_altitude_m
        for box in self.boxes:
            ok &= ~box.inside(pts)
        if self._area is not None:
            ok &= covers(self._area, pts[:, 0], pts[:, 1])
        return ok

    def valid(self, pts: np.ndarray) -> bool:
        """True when every point is valid; cheapest checks first, stopping at the first miss."""
        pts = np.atleast_2d(np.asarray(pts, float))
        z = pts[:, 2]
        if z.min() < self.min_depth_m or z.max() > self.max_depth_m:
            return False
        for box in self.boxes:
            if np.any(box.inside(pts)):
                return False
        if self.seabed is not None and np.any(
            self.seabed.depth_at(pts[:, 0], pts[:, 1]) - z < self.min_altitude_m
        ):
            return False
        return self._area is None or bool(np.all(covers(self._area, pts[:, 0], pts[:, 1])))
