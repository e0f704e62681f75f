"""Detection as a process over the whole mission: soundings are added as they arrive, and each
`update()` refits only the cells that changed, then reports targets and gaps over everything.

A cell's own plane depends on its own soundings alone (its draws are its own, see draws), the
neighbour check and the target search are redone over the whole grid from the cached fits, and
a target keeps its id from report to report. So an update gives exactly what a batch detection
over the same soundings would, and costs what the new soundings cost.
Pure: no bus and no clock; `timings` is the compute time of each stage. What it finds is in the
bus's types (radians); degrees are for the report and `detect()`, at their edges.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from schemas.bathymetry import BathymetryModel
from schemas.detection import CoverageGap, DetectedTarget
from schemas.geometry import as_polygon, contains
from services.detector.gaps import find_gaps
from services.detector.identity import Identities
from services.detector.passes import SMILE_ALLOWANCE, view
from services.detector.planes import (
    MIN_FIT_POINTS,
    NEIGHBOUR_RADIUS,
    UNDER_SEABED_M,
    Grid,
    OwnFit,
    PlaneFit,
    RefitCache,
    cell_ids,
    fit_own,
    plane_depth,
    settle,
)
from services.detector.significance import Evidence, judge
from services.detector.store import CellStore
from services.detector.targets import TargetBox, find_targets

# Soundings this many local noise sigmas above their plane may belong to a target's rim or
# walls (the lower of the two thresholds; see find_targets), but never less than half the
# minimum target height, nor more than all of it. Five, because sigma is a median over the
# swath while depth noise is largest under the keel (range noise times the cosine of the beam
# angle): there a seabed sounding still needs some 4 of its own sigmas (odds 3e-5) to pass.
RIM_SIGMAS = 5.0
# Soundings closer than this many times the sounding spacing of the sparsest tenth of the
# cells are linked into one cluster: every object's soundings then chain together even at the
# swath edge, while objects a few metres apart stay apart. Under the keel the beams lie close
# across track but a ping's spacing apart along it, so the link also spans that many pings.
LINK_SPACINGS = 2.0
LINK_PINGS = 1.5
MIN_LINK_M = 0.5


@dataclass
class Findings:
    """What an update found, in the bus's types: targets with their ids (each one's
    `found_t_s` and `found_in` are the service's to say), and gaps with the gap-grid cells
    they cover. `new_ids` are the targets no earlier update had."""

    targets: list[DetectedTarget]
    gaps: list[CoverageGap]
    bathymetry: BathymetryModel
    soundings: int  # soundings used: those inside the plane grid
    noise_m: float  # median noise of the seabed cells about their planes
    new_ids: list[int] = field(default_factory=list)
    merged: dict[int, int] = field(default_factory=dict)  # every retired id -> the id it joined
    rejected: list[Evidence] = field(default_factory=list)  # clusters judged seabed texture
    changed_cells: int = 0  # cells refitted by this update
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage


class Detection:
    """Targets and coverage gaps over a survey area, kept up to date as soundings arrive.

    area: the survey polygon [[north, east], ...] m. cell: side of a plane and gap cell, m.
    min_target_height: m above the local seabed plane. min_soundings: a cell with fewer is a
    gap. ping_spacing: m between pings along track (speed over ping rate). seed: the cells'
    random draws, so a run can be repeated exactly.

    Soundings with a NaN or an infinity are dropped, and so are those beyond the plane grid
    (the area's bounding box and one cell round it); those in that margin still help fit the
    planes at the area's edge. A target counts when its box centre is inside the area; a gap
    cell when its centre is. Soundings are kept as float64, so a float32 survey loses nothing
    and one in float64 keeps every sounding in the cell it falls in.
    """

    def __init__(self, area: Sequence[Sequence[float]], cell: float = 5.0,
                 min_target_height: float = 0.5, min_soundings: int = 1, *,
                 ping_spacing: float = 0.75, seed: int = 0) -> None:
        if cell <= 0 or min_target_height <= 0:
            raise ValueError("cell and min_target_height must be positive")
        self.poly = as_polygon(area)
        self.min_target_height = float(min_target_height)
        self.min_soundings = int(min_soundings)
        self.seed = int(seed)
        self.ping_spacing_m = float(ping_spacing)
        # The area's bounding box holds every sounding inside the area; the grid adds one cell.
        self.grid = Grid.covering(self.poly.min(axis=0), self.poly.max(axis=0), cell)
        self.store = CellStore(self.grid)
        self.own = OwnFit.empty(self.grid.size, 0.5 * self.min_target_height)
        self.identities = Identities()
        self._dirty = np.zeros(self.grid.size, dtype=bool)
        self._fit: PlaneFit | None = None
        self._store_s = 0.0  # spent keeping soundings since the last update
        self._refits: RefitCache = {}
        # Candidate soundings (above their cell's rim threshold), by cell, from the last update.
        self._cand_cells = np.zeros(0, dtype=np.int64)
        self._cand_pts = np.zeros((0, 3))
        self._cand_height = np.zeros(0, np.float32)
        self._cand_arrival = np.zeros(0, np.int64)
        # Soundings per cell that may be seabed (not too far under its plane, see
        # UNDER_SEABED_M), from the last update: what coverage counts.
        self._seabed_counts = np.zeros(self.grid.size, dtype=np.int64)

    def add(self, soundings: np.ndarray) -> None:
        """Keep soundings (N, 3) [north, east, depth] m, depth positive down."""
        pts = np.asarray(soundings)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"soundings must be (N, 3) [north, east, depth], got {pts.shape}")
        started = time.perf_counter()
        self._dirty[self.store.add(pts)] = True
        self._store_s += time.perf_counter() - started

    @property
    def soundings(self) -> int:
        return len(self.store)

    def ids(self) -> dict:
        """The targets' ids as they stand (JSON-ready), for `restore_ids` in a new Detection."""
        ids = self.identities
        return {"known": [t.model_dump(mode="json") for t in ids.known.values()],
                "next_id": ids.next_id,
                "retired": [[k, v] for k, v in sorted(ids.retired.items())]}

    def restore_ids(self, ids: dict) -> None:
        """Take the ids of another Detection (`ids()`): an update over the same soundings then
        gives its targets the ids they had there, and new ones the ids after them."""
        known = [DetectedTarget.model_validate(t) for t in ids["known"]]
        self.identities.known = {t.id: t for t in known}
        self.identities.next_id = int(ids["next_id"])
        self.identities.retired = {int(k): int(v) for k, v in ids.get("retired", [])}

    def update(self) -> Findings:
        """Refit the cells with new soundings and report over all of them."""
        t0 = time.perf_counter()
        timings = {"store": self._store_s}
        self._store_s = 0.0
        dirty = np.flatnonzero(self._dirty)
        self._dirty[:] = False
        if len(dirty):
            b, _ = self.store.gather(dirty)
            self.own.update(dirty, fit_own(b, dirty, self.min_target_height, self.grid.cell_m,
                                           self.seed))
        t1 = time.perf_counter()
        timings["own_fit"] = t1 - t0
        fit = settle(self.grid, self.own, lambda cells: self.store.gather(cells)[0],
                     self.min_target_height, self.seed, self._refits)
        t2 = time.perf_counter()
        timings["neighbours"] = t2 - t1
        changed = self._changed_cells(fit, dirty)
        self._fit = fit
        self._refresh_candidates(fit, changed)
        t3 = time.perf_counter()
        timings["candidates"] = t3 - t2
        boxes, rejected = self._targets(fit)
        targets, new_ids = self.identities.assign(boxes)
        t4 = time.perf_counter()
        timings["targets"] = t4 - t3
        gaps = self._gaps()
        timings["gaps"] = time.perf_counter() - t4
        g = self.grid
        bathy = BathymetryModel(t_s=0.0, origin_m=(g.origin_n_m, g.origin_e_m), cell_m=g.cell_m,
                                planes=fit.planes)
        timings["total"] = time.perf_counter() - t0 + timings["store"]
        return Findings(targets=targets, gaps=gaps, bathymetry=bathy, soundings=len(self.store),
                        noise_m=fit.noise_m, new_ids=new_ids, merged=dict(self.identities.retired),
                        rejected=rejected, changed_cells=len(changed), timings=timings)

    def _changed_cells(self, fit: PlaneFit, dirty: np.ndarray) -> np.ndarray:
        """Cells whose candidates may differ from the last update's: new soundings, or a
        final plane or local noise that moved."""
        if self._fit is None:
            return np.flatnonzero(self.store.counts)
        moved = (np.any(fit.planes != self._fit.planes, axis=-1)
                 | (fit.local_noise_m != self._fit.local_noise_m)).ravel()
        moved[dirty] = True
        return np.flatnonzero(moved & (self.store.counts > 0))

    def rim_m(self, fit: PlaneFit) -> np.ndarray:
        """Per cell (flat): height above the plane from which a sounding is a candidate."""
        h = self.min_target_height
        return np.clip(RIM_SIGMAS * fit.local_noise_m.ravel(), 0.5 * h, h)

    def _refresh_candidates(self, fit: PlaneFit, cells: np.ndarray) -> None:
        """The listed cells' candidate soundings and seabed counts, from the final planes."""
        if not len(cells):
            return
        b, pts, arrival = self.store.gather_arrivals(cells)
        height = plane_depth(fit.planes.reshape(-1, 3), b) - b.depth_m
        keep = height > np.repeat(self.rim_m(fit).astype(np.float32), b.counts)
        on_seabed = b.cell[height > -UNDER_SEABED_M]
        self._seabed_counts[cells] = np.bincount(on_seabed, minlength=self.grid.size)[cells]
        stale = np.isin(self._cand_cells, cells)
        cand_cells = np.concatenate([self._cand_cells[~stale], b.cell[keep].astype(np.int64)])
        order = np.argsort(cand_cells, kind="stable")  # by cell, arrival order within
        self._cand_cells = cand_cells[order]
        self._cand_pts = np.concatenate([self._cand_pts[~stale], pts[keep]])[order]
        self._cand_height = np.concatenate([self._cand_height[~stale], height[keep]])[order]
        self._cand_arrival = np.concatenate([self._cand_arrival[~stale], arrival[keep]])[order]

    def _targets(self, fit: PlaneFit) -> tuple[list[TargetBox], list[Evidence]]:
        """The significant boxes centred in the area, and the evidence of those judged not."""
        planes = fit.planes.reshape(-1, 3)

        def surroundings(centre: np.ndarray, radius_m: float) -> tuple[np.ndarray, np.ndarray]:
            b, pts = self.store.gather(self._cells_in_square(centre, radius_m))
            height = plane_depth(planes, b) - b.depth_m
            return pts[:, :2].astype(np.float64), height.astype(np.float64)

        pts = self._cand_pts
        members: list[np.ndarray] = []
        boxes = find_targets(pts[:, :2].astype(np.float64), pts[:, 2].astype(np.float64),
                             self._cand_height.astype(np.float64), self.min_target_height,
                             self._link_m(), surroundings, members=members)
        if boxes:
            centres = np.array([b.center_ne_m for b in boxes])
            inside = contains(self.poly, centres[:, 0], centres[:, 1])
            picked = [(b, m) for b, m, ok in zip(boxes, members, inside, strict=True) if ok]
            boxes, members = [b for b, _ in picked], [m for _, m in picked]
        kept, rejected = [], []
        for box, idx in zip(boxes, members, strict=True):
            if judge(evidence := self._evidence(fit, box, idx)):
                kept.append(box)
            else:
                rejected.append(evidence)
        return kept, rejected

    def _evidence(self, fit: PlaneFit, box: TargetBox, idx: np.ndarray) -> Evidence:
        """What a box offers, its soundings (candidate indices) `idx`, judged pass by pass.

        Noise about one plane that a pass's steady offset inflates past SMILE_ALLOWANCE is
        scaled back to that allowance: the smile is a smooth bias of each pass, not random
        scatter, and an object's top rises above each pass's own seabed by its height whatever
        the bias. The box's height is the one each pass saw, above its own sheet: a smile's
        sheet then stands nowhere, and an object on it stands its own height.
        """
        g = self.grid
        # Centres kept are inside the area, so inside the grid.
        cell = int(cell_ids(g, np.array([box.center_ne_m]))[0])
        noise = float(fit.local_noise_m.ravel()[cell])
        i, j = divmod(cell, g.cols)
        r = NEIGHBOUR_RADIUS  # the block whose trusted cells make the local noise
        ii, jj = np.meshgrid(np.arange(max(i - r, 0), min(i + r + 1, g.rows)),
                             np.arange(max(j - r, 0), min(j + r + 1, g.cols)), indexing="ij")
        block = (ii * g.cols + jj).ravel()
        b, _, arrival = self.store.gather_arrivals(block)
        height = (plane_depth(fit.planes.reshape(-1, 3), b) - b.depth_m).astype(np.float64)
        seabed = height <= np.repeat(self.rim_m(fit), b.counts)
        trusted = block[np.isfinite(fit.seabed_noise_m.ravel()[block])]
        passes = view(b.cell, arrival, height, seabed, trusted, noise)
        noise /= max(1.0, passes.inflation / SMILE_ALLOWANCE)
        # Each of the box's soundings found in the block by its cell and arrival (both sorted).
        span = self.store.arrived + 1
        key = b.cell.astype(np.int64) * span + arrival
        want = self._cand_cells[idx] * span + self._cand_arrival[idx]
        at = np.minimum(np.searchsorted(key, want), max(len(key) - 1, 0))
        found = key[at] == want if len(key) else np.zeros(len(want), bool)
        sheet = np.where(found, passes.sheet_offset_m()[at] if len(key) else 0.0, 0.0)
        seen = None
        if np.any(sheet != 0.0):
            seen = float(np.median(self._cand_height[idx].astype(np.float64) - sheet))
        return Evidence(box, noise, self._density(cell), self.min_target_height, seen)

    def _gaps(self) -> list[CoverageGap]:
        g = self.grid
        cn, ce = g.centres()
        inside = contains(self.poly, cn, ce)
        counts = self._seabed_counts.reshape(g.rows, g.cols)
        found = find_gaps(counts, inside, self.min_soundings, (g.origin_n_m, g.origin_e_m),
                          g.cell_m)
        return [CoverageGap(id=k, polygon_m=x.polygon_ne_m, area_m2=x.area_m2, cells=x.cells)
                for k, x in enumerate(found)]

    def _density(self, cell: int) -> float:
        """Soundings per m^2 of the seabed around a cell: the median of the 5 x 5 block's
        cells that hold any."""
        g = self.grid
        i, j = divmod(cell, g.cols)
        block = self.store.counts.reshape(g.rows, g.cols)[max(i - 2, 0):i + 3, max(j - 2, 0):j + 3]
        have = block[block > 0]
        return float(np.median(have)) / g.cell_m**2 if len(have) else 0.0

    def _cells_in_square(self, centre: np.ndarray, radius_m: float) -> np.ndarray:
        """Sorted ids of the cells that the square centre +- radius touches."""
        g = self.grid
        origin = np.array([g.origin_n_m, g.origin_e_m])
        lo = np.floor((centre - radius_m - origin) / g.cell_m)
        hi = np.floor((centre + radius_m - origin) / g.cell_m)
        i0, j0 = np.maximum(lo, 0).astype(int)
        i1, j1 = np.minimum(hi, [g.rows - 1, g.cols - 1]).astype(int)
        if i1 < i0 or j1 < j0:
            return np.zeros(0, dtype=np.int64)
        ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        return (ii * g.cols + jj).ravel()

    def _link_m(self) -> float:
        """Cluster link distance from the sounding spacing in the sparsest tenth of the cells."""
        counts = self.store.counts
        cell_m = self.grid.cell_m
        dense = counts[counts >= MIN_FIT_POINTS]
        if not len(dense):
            return 0.5 * cell_m
        spacing = 1.0 / np.sqrt(np.percentile(dense, 10) / cell_m**2)
        link = max(LINK_SPACINGS * spacing, LINK_PINGS * self.ping_spacing_m)
        return float(np.clip(link, MIN_LINK_M, 0.5 * cell_m))
