"""Straight passes of the multibeam over the simulated world, without the vehicle model: what
a vehicle flying a line steadily would ping. For tests and benchmarks of detection, where the
turns between lines add nothing."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sim_frontseat.payload.multibeam import MultibeamSonar

Point3 = tuple[float, float, float]


def pings_along(sonar: MultibeamSonar, a: Point3, b: Point3,
                spacing_m: float) -> list[np.ndarray]:
    """The soundings (K, 3) float32 of each ping, spacing_m apart from a to b at the line's
    depth (interpolated) and heading."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    heading = math.atan2(b[1] - a[1], b[0] - a[0])
    out = []
    for s in np.arange(0.0, length + spacing_m / 2, spacing_m):
        f = s / max(length, 1e-9)
        p = [a[k] + f * (b[k] - a[k]) for k in range(3)]
        out.append(sonar.ping(p[0], p[1], p[2], heading).astype(np.float32))
    return out


def pings_along_lines(sonar: MultibeamSonar, lines: Sequence[tuple[Point3, Point3]],
                      spacing_m: float) -> list[np.ndarray]:
    return [p for a, b in lines for p in pings_along(sonar, a, b, spacing_m)]
