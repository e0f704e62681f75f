"""The detector's entry point (design 4.5): soundings and a survey area in, targets and gaps
out, as one update of a fresh `Detection` (which the service keeps for the whole mission).

Pure: no bus and no clock; `timings` is the compute time of each stage, for the report.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from services.detector.detection import Detection, DetectResult


def detect(
    soundings: np.ndarray,
    area: Sequence[Sequence[float]],
    cell: float = 5.0,
    min_target_height: float = 0.5,
    min_soundings: int = 1,
    *,
    ping_spacing: float = 0.75,
    seed: int = 0,
) -> DetectResult:
    """Targets and coverage gaps in multibeam soundings over a survey area.

    soundings: (N, 3) [north, east, depth] m, depth positive down. area: the survey polygon
    [[north, east], ...] m. cell: side of a plane and gap cell, m. min_target_height: m above
    the local seabed plane. min_soundings: a cell with fewer is a gap. ping_spacing: m between
    pings along track. seed: the random draws, so a run can be repeated exactly. See
    Detection for what is kept and what counts.
    """
    detection = Detection(area, cell, min_target_height, min_soundings,
                          ping_spacing=ping_spacing, seed=seed)
    detection.add(soundings)
    return detection.update()
