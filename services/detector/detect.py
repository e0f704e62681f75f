"""The detector's entry point (design 4.5): soundings and a survey area in, targets and gaps
out, as one update of a fresh `Detection` (which the service keeps for the whole mission).

Pure: no bus and no clock; `timings` is the compute time of each stage, for the report. Its
result is in the report's terms (a target's yaw in degrees): this is one of the detector's
edges, where its bus types (radians) are told as the report tells them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from schemas.bathymetry import BathymetryModel
from schemas.report import ReportGap, ReportTarget
from services.detector.detection import Detection, Findings
from services.detector.significance import Evidence


@dataclass
class DetectResult:
    """What `detect` found. `targets[i]`: .center [n, e], .size [length, width, height],
    .yaw (degrees), .top_depth; `gaps[i]` (.polygon, .area) covers `gap_cells[i]` cells of
    the gap grid. The rest as in Findings."""

    targets: list[ReportTarget]
    gaps: list[ReportGap]
    gap_cells: list[int]
    bathymetry: BathymetryModel
    soundings: int  # soundings used: those inside the plane grid
    noise_m: float  # median noise of the seabed cells about their planes
    new_ids: list[int] = field(default_factory=list)
    merged: dict[int, int] = field(default_factory=dict)
    rejected: list[Evidence] = field(default_factory=list)
    changed_cells: int = 0
    timings: dict[str, float] = field(default_factory=dict)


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
    return as_result(detection.update())


def as_result(found: Findings) -> DetectResult:
    """Findings in the report's terms."""
    return DetectResult(
        targets=[ReportTarget(id=t.id, center=t.center_m, size=t.size_m,
                              yaw=float(np.degrees(t.yaw_rad)), top_depth=t.top_depth_m,
                              points=t.points) for t in found.targets],
        gaps=[ReportGap.of(g) for g in found.gaps],
        gap_cells=[g.cells for g in found.gaps], bathymetry=found.bathymetry,
        soundings=found.soundings, noise_m=found.noise_m, new_ids=found.new_ids,
        merged=found.merged, rejected=found.rejected, changed_cells=found.changed_cells,
        timings=found.timings)
