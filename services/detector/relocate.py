"""A target found again in the newest soundings, in the navigation frame they were placed in:
the detector's own detection, run afresh over a square round where the target should be, on
nothing but the soundings of the approach (so that no older frame mixes in), and the box that
is the target, the one nearest where it should be with a footprint of its size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from services.detector.detection import Detection
from services.detector.identity import target_footprint

# A box seen again is the same object when its footprint is within this factor of the one
# found first (a side view from one line sees a little less, or a little more of its walls).
AREA_FACTOR = 3.0
WHOLE_MARGIN_M = 2.0  # a larger box takes in where a part of it was seen, within this


@dataclass(frozen=True)
class Sighting:
    seen: bool
    center_ne_m: tuple[float, float] | None = None
    top_depth_m: float | None = None
    size_m: tuple[float, float, float] | None = None
    points: int = 0
    reason: str = ""


def relocate(soundings: np.ndarray, expected_ne_m: tuple[float, float], radius_m: float,
             size_m: tuple[float, float, float], *, cell_m: float, min_target_height_m: float,
             ping_spacing_m: float, seed: int = 0) -> Sighting:
    """Where the target of `size_m` ([length, width, height]) expected at `expected_ne_m` is in
    `soundings` (N, 3) [north, east, depth], looked for within `radius_m` of it."""
    half = radius_m + max(size_m[0], size_m[1]) / 2 + 2 * cell_m
    n0, e0 = expected_ne_m
    pts = np.asarray(soundings, dtype=np.float64)
    near = (np.abs(pts[:, 0] - n0) <= half) & (np.abs(pts[:, 1] - e0) <= half)
    pts = pts[near]
    if len(pts) == 0:
        return Sighting(False, reason="no soundings near where it should be")
    square = [(n0 - half, e0 - half), (n0 - half, e0 + half), (n0 + half, e0 + half),
              (n0 + half, e0 - half)]
    local = Detection(square, cell=cell_m, min_target_height=min_target_height_m,
                      ping_spacing=ping_spacing_m, seed=seed)
    local.add(pts)
    found = local.update()
    area = max(size_m[0] * size_m[1], 1e-6)
    best: tuple[float, int] | None = None
    for k, t in enumerate(found.targets):
        off = math.dist(t.center_m, expected_ne_m)
        ratio = max(t.size_m[0] * t.size_m[1], 1e-6) / area
        # Of its size, or larger and over where it should be: the survey saw part of it (at
        # the area's edge, say), the line beside it sees it whole.
        whole = ratio > AREA_FACTOR and target_footprint(t).buffer(WHOLE_MARGIN_M).contains(
            shapely.Point(expected_ne_m))
        if off <= radius_m and (1 / AREA_FACTOR <= ratio <= AREA_FACTOR or whole) \
                and (best is None or off < best[0]):
            best = (off, k)
    if best is None:
        sizes = [f"{t.size_m[0]:.1f}x{t.size_m[1]:.1f} m at "
                 f"{math.dist(t.center_m, expected_ne_m):.1f} m" for t in found.targets][:4]
        return Sighting(False, reason=(f"no box of its size within {radius_m:.1f} m in "
                                       f"{len(pts)} soundings" + (f"; saw {', '.join(sizes)}"
                                                                  if sizes else "")))
    t = found.targets[best[1]]
    return Sighting(True, center_ne_m=t.center_m, top_depth_m=t.top_depth_m, size_m=t.size_m,
                    points=t.points)
