"""The detector's entry point (design 4.5): soundings and a survey area in, targets and gaps out.

Pure: no bus and no clock; `timings` is the compute time of each stage, for the report.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from schemas.bathymetry import BathymetryModel
from schemas.geometry import as_polygon, contains
from schemas.report import ReportGap, ReportTarget
from services.detector.gaps import find_gaps
from services.detector.planes import (
    MIN_FIT_POINTS,
    Binned,
    Grid,
    bin_soundings,
    concat_ranges,
    fit_planes,
    plane_depth,
)
from services.detector.targets import find_targets

# Soundings this many noise sigmas above their plane may belong to a target's rim or walls
# (the lower of the two thresholds; see find_targets), but never less than half the minimum
# target height. Five, because sigma is a median over the swath while depth noise is largest
# under the keel (range noise times the cosine of the beam angle): there a seabed sounding
# still needs some 4 of its own sigmas (odds 3e-5) to pass and widen a nearby target's box.
RIM_SIGMAS = 5.0
# Soundings closer than this many times the sounding spacing of the sparsest tenth of the
# cells are linked into one cluster: every object's soundings then chain together even at the
# swath edge, while objects a few metres apart stay apart.
LINK_SPACINGS = 2.0
MIN_LINK_M = 0.5


@dataclass
class DetectResult:
    """What detect() found. `gaps[i]` covers `gap_cells[i]` cells of the gap grid."""

    targets: list[ReportTarget]
    gaps: list[ReportGap]
    gap_cells: list[int]
    bathymetry: BathymetryModel
    soundings: int  # soundings used: those inside the plane grid
    noise_m: float  # robust std of the seabed soundings about their planes
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage


def detect(
    soundings: np.ndarray,
    area: Sequence[Sequence[float]],
    cell: float = 5.0,
    min_target_height: float = 0.5,
    min_soundings: int = 1,
    *,
    seed: int = 0,
) -> DetectResult:
    """Targets and coverage gaps in multibeam soundings over a survey area.

    soundings: (N, 3) [north, east, depth] m, depth positive down (float32 or float64).
    area: the survey polygon [[north, east], ...] m. cell: side of a plane and gap cell, m.
    min_target_height: m above the local seabed plane. min_soundings: a cell with fewer is a
    gap. seed: RANSAC's random stream, so a run can be repeated exactly.

    Soundings with a NaN or an infinity are dropped, and so are those beyond the plane grid
    (the area's bounding box and one cell round it); those in that margin still help fit the
    planes at the area's edge. A target counts when its box centre is inside the area; a gap
    cell when its centre is.
    """
    if cell <= 0 or min_target_height <= 0:
        raise ValueError("cell and min_target_height must be positive")
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    pts = np.asarray(soundings)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"soundings must be (N, 3) [north, east, depth], got {pts.shape}")
    if pts.dtype.kind != "f":
        pts = pts.astype(np.float64)
    finite = np.isfinite(pts).all(axis=1)
    if not finite.all():
        pts = pts[finite]
    poly = as_polygon(area)
    rng = np.random.default_rng(seed)

    # The area's bounding box holds every sounding inside the area; the grid adds one cell.
    grid = Grid.covering(poly.min(axis=0), poly.max(axis=0), cell)
    binned = bin_soundings(grid, pts)
    t1 = time.perf_counter()
    timings["bin"] = t1 - t0

    fit = fit_planes(grid, binned, min_target_height, rng, timings)
    t2 = time.perf_counter()

    height = plane_depth(fit.planes.reshape(-1, 3), binned) - binned.depth_m
    rim = float(np.clip(RIM_SIGMAS * fit.noise_m, 0.5 * min_target_height, min_target_height))
    cand = np.flatnonzero(height > rim)
    src = binned.order[cand]

    def surroundings(centre: np.ndarray, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
        sel = _in_square(grid, binned, centre, radius_m)
        return pts[binned.order[sel], :2].astype(np.float64), height[sel].astype(np.float64)

    boxes = find_targets(
        pts[src, :2].astype(np.float64),
        pts[src, 2].astype(np.float64),
        height[cand].astype(np.float64),
        min_target_height,
        _link_m(binned.counts, grid.cell_m),
        surroundings,
    )
    if boxes:
        centres = np.array([b.center_ne_m for b in boxes])
        boxes = [b for b, ok in zip(boxes, contains(poly, centres[:, 0], centres[:, 1]),
                                    strict=True) if ok]
    targets = [
        ReportTarget(
            id=k,
            center=b.center_ne_m,
            size=(b.length_m, b.width_m, b.height_m),
            yaw=float(np.degrees(b.yaw_rad)),
            top_depth=b.top_depth_m,
            points=b.points,
        )
        for k, b in enumerate(boxes)
    ]
    t3 = time.perf_counter()
    timings["targets"] = t3 - t2

    cn, ce = grid.centres()
    inside = contains(poly, cn, ce)
    counts = binned.counts.reshape(grid.rows, grid.cols)
    found = find_gaps(counts, inside, min_soundings, (grid.origin_n_m, grid.origin_e_m), cell)
    gaps = [ReportGap(id=k, polygon=g.polygon_ne_m, area=g.area_m2) for k, g in enumerate(found)]
    t4 = time.perf_counter()
    timings["gaps"] = t4 - t3

    bathy = BathymetryModel(
        t_s=0.0, origin_m=(grid.origin_n_m, grid.origin_e_m), cell_m=cell, planes=fit.planes
    )
    timings["total"] = time.perf_counter() - t0
    return DetectResult(
        targets=targets,
        gaps=gaps,
        gap_cells=[g.cells for g in found],
        bathymetry=bathy,
        soundings=len(binned),
        noise_m=fit.noise_m,
        timings=timings,
    )


def _in_square(grid: Grid, b: Binned, centre: np.ndarray, radius_m: float) -> np.ndarray:
    """Sorted indices of the soundings in the cells that the square centre +- radius touches."""
    lo = np.floor((centre - radius_m - [grid.origin_n_m, grid.origin_e_m]) / grid.cell_m)
    hi = np.floor((centre + radius_m - [grid.origin_n_m, grid.origin_e_m]) / grid.cell_m)
    i0, j0 = np.maximum(lo, 0).astype(int)
    i1, j1 = np.minimum(hi, [grid.rows - 1, grid.cols - 1]).astype(int)
    if i1 < i0 or j1 < j0:
        return np.zeros(0, dtype=np.int64)
    ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
    flat = (ii * grid.cols + jj).ravel()
    return concat_ranges(b.starts[flat], b.counts[flat])


def _link_m(counts: np.ndarray, cell_m: float) -> float:
    """Cluster link distance from the sounding spacing in the sparsest tenth of the cells."""
    dense = counts[counts >= MIN_FIT_POINTS]
    if not len(dense):
        return 0.5 * cell_m
    spacing = 1.0 / np.sqrt(np.percentile(dense, 10) / cell_m**2)
    return float(np.clip(LINK_SPACINGS * spacing, MIN_LINK_M, 0.5 * cell_m))
