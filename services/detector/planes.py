"""The seabed as a grid of planes: one RANSAC plane per cell, fitted for every cell at once.

Soundings are sorted by cell so that each cell is one contiguous slice; hypotheses, inlier counts
and least-squares refinements are array operations over all cells together.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from services.detector.draws import uniform

Key = tuple[int, int]  # (seed, stream) of a cell's draws
# Streams of draws, one per use, so that no two stages share random numbers.
FIRST, FINAL, REDO, NOISE_FIRST, NOISE_FINAL = 0, 10, 20, 30, 40

# RANSAC hypotheses per cell. With a fraction w of a cell's soundings on the seabed, H
# hypotheses all miss it with probability (1 - w^3)^H: 0.5 % at w = 0.5 and 0.02 % at w = 0.6
# for H = 40. Cells where the seabed holds less (a target over most of them) are left to the
# thorough round below and to the neighbour check in fit_planes.
HYPOTHESES = 40
# Soundings per cell on which every hypothesis is scored (drawn with replacement). A fixed
# subsample keeps the cost independent of density and settles the clear cells: bare seabed,
# where the best hypothesis holds nearly all of them.
SCORE_POINTS = 32
CLEAR_FRACTION = 0.8
# A cell that is not clear (a target or a wall in it, a step in the seabed) is fitted again
# with more hypotheses counted on all of its soundings: 32 draws cannot tell a rough seabed
# hypothesis from a tilted one cutting through the seabed and a target's top once there are
# dozens of the latter to pick the luckiest from. Its best few are polished by least squares
# before the final count (locally optimised RANSAC, Chum, Matas and Kittler 2003).
THOROUGH_HYPOTHESES = 120
FINALISTS = 4
# A hypothesis loses this many points per sounding clearly under it (deeper than twice the
# inlier threshold, four sigma, so that noise alone almost never counts). Targets stand on the
# seabed, so nothing real lies under it: a plane on a target's top, or one tilted to cut through
# the seabed on one side and a target on the other, has the seabed beneath it. With 3, the
# seabed wins a cell as long as it holds more than a fifth of the soundings.
BELOW_PENALTY = 3
# A cell needs this many soundings (and inliers) for a plane of its own: three define a plane,
# the rest make the inlier count and the slope mean something (slope error ~ sigma / sqrt(n)).
MIN_FIT_POINTS = 10
# A sounding this far under its cell's seabed plane is no echo of the seabed: nothing real
# lies beneath it, and a spike (a return from anywhere along the beam, fish, bubbles,
# multipath) lands there when its range runs past the seabed, carried outwards along the beam,
# often into the unsounded strip beyond the swath. Such soundings do not make a cell covered.
# Real soundings stay well inside it: range noise (4 sigma of 0.1 m), a plane filled across
# a few cells of a hill, and the smile of a 5 m/s sound-speed error at a 65 degree beam, which
# drops the outermost soundings under the plane of the inner ones by some 0.5 m at 40 m of
# altitude. A spike past the seabed by less still counts, but it lies within tan(beam angle)
# times this of the real soundings beside it, so it can only hide a gap cell it nearly
# touches. Nor do they make a cell any less clear (see _ransac): they say nothing of whether
# one plane holds its seabed.
UNDER_SEABED_M = 1.0
# Hypotheses from nearly collinear triples, or steeper than 45 degrees (a target's wall, not a
# seabed), are not considered.
MIN_TRIANGLE_M2 = 0.05
MAX_SLOPE = 1.0
# Least-squares refinements of each RANSAC winner (re-selecting inliers each time): the second
# pass only moves a plane by millimetres, a third by nothing measurable.
REFINE_PASSES = 2
# Neighbour check: a cell's plane is compared with the planes of the cells within this many
# cells (the 5x5 block) at the midpoints between their centres, where two tangent planes of a
# smooth (locally quadratic) seabed agree exactly; a 5x5 block outvotes a target covering up to
# about 3x3 cells in one pass, and peeling repeats inwards for larger ones.
NEIGHBOUR_RADIUS = 2
MIN_NEIGHBOURS = 3
MAX_PEEL_PASSES = 8
# Each cell measures its own noise, as 1.4826 times the median absolute residual (robust to
# a target covering up to half of it) of this many soundings drawn from it: a first fit with
# the coarse threshold, then the real one with INLIER_SIGMAS of that noise. A cell's estimate is
# good to some 15 %; the local noise (below) is a median of 25 of them.
NOISE_POINTS = 64
# Inlier threshold, in noise sigmas. Two, not the usual three: the seabed's band and the band
# of a minimum-height target's top must not touch even at the noisiest (0.1 m against 0.5 m),
# or a plane halfway between them scores as well as either. Floor: float32 depths and a
# plane's curvature misfit over a cell.
INLIER_SIGMAS = 2.0
MIN_INLIER_M = 0.02
# A cell's plane above its neighbours' by this fraction of the minimum target height (at the
# midpoints, see lifted_cells) is a target's top; so is a plane that differs from what its
# neighbours predict by as much anywhere in the cell. Plane-to-plane differences on a bare
# seabed are a few centimetres (fit noise and the hills' third derivative).
LIFT_FRACTION = 0.25


@dataclass(frozen=True)
class Grid:
    """A regular grid of square cells over north (rows) and east (columns)."""

    origin_n_m: float
    origin_e_m: float
    cell_m: float
    rows: int
    cols: int

    @classmethod
    def covering(cls, lo_ne: np.ndarray, hi_ne: np.ndarray, cell_m: float) -> Grid:
        """The cells over the box [lo, hi], plus a margin of one cell all round."""
        span = np.maximum(np.asarray(hi_ne, float) - np.asarray(lo_ne, float), 0.0)
        rows, cols = (np.maximum(np.ceil(span / cell_m), 1).astype(int) + 2).tolist()
        return cls(float(lo_ne[0]) - cell_m, float(lo_ne[1]) - cell_m, float(cell_m), rows, cols)

    @property
    def size(self) -> int:
        return self.rows * self.cols

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) arrays of the north and east of every cell centre, m."""
        n = self.origin_n_m + (np.arange(self.rows) + 0.5) * self.cell_m
        e = self.origin_e_m + (np.arange(self.cols) + 0.5) * self.cell_m
        return np.meshgrid(n, e, indexing="ij")


@dataclass
class Binned:
    """The soundings inside a grid, sorted by cell, in coordinates local to their cell."""

    order: np.ndarray  # (n,) index into the input of each sorted sounding
    cell: np.ndarray  # (n,) flat cell id (row * cols + col), non-decreasing
    dn_m: np.ndarray  # (n,) north offset from its cell's centre, float32
    de_m: np.ndarray  # (n,) east offset from its cell's centre, float32
    depth_m: np.ndarray  # (n,) float32
    counts: np.ndarray  # (cells,) soundings per cell
    starts: np.ndarray  # (cells,) index of each cell's first sounding

    def __len__(self) -> int:
        return len(self.order)


def cell_ids(grid: Grid, soundings: np.ndarray) -> np.ndarray:
    """The flat cell id (row * cols + col) of each sounding, grid.size for those outside."""
    pts = np.asarray(soundings)
    dt = np.float32 if pts.dtype == np.float32 else np.float64
    inv = dt(1.0 / grid.cell_m)
    i = np.floor((pts[:, 0] - dt(grid.origin_n_m)) * inv)
    j = np.floor((pts[:, 1] - dt(grid.origin_e_m)) * inv)
    inside = (i >= 0) & (i < grid.rows) & (j >= 0) & (j < grid.cols)
    return np.where(inside, i * grid.cols + j, grid.size).astype(np.int64)


def bin_soundings(grid: Grid, soundings: np.ndarray) -> Binned:
    """Sort the soundings that fall inside the grid by cell.

    Arithmetic stays in the input's precision (float32 soundings resolve a 5 m cell to well
    under a millimetre tens of kilometres out); offsets and depths are kept as float32.
    """
    pts = np.asarray(soundings)
    # Soundings outside the grid get the key one past the last cell and sort to the end.
    flat = cell_ids(grid, pts)
    # numpy sorts 16-bit keys with a radix sort, several times faster than a comparison sort.
    key = flat.astype(np.uint16 if grid.size < 1 << 16 else np.int64)
    perm = np.argsort(key, kind="stable")
    counts = np.bincount(key, minlength=grid.size + 1)[: grid.size]
    order = perm[: int(counts.sum())]
    sorted_pts = np.take(pts, order, axis=0)
    cn, ce = grid.centres()
    return Binned(
        order=order,
        cell=np.repeat(np.arange(grid.size, dtype=np.int32), counts),
        dn_m=(sorted_pts[:, 0] - np.repeat(cn.ravel(), counts)).astype(np.float32),
        de_m=(sorted_pts[:, 1] - np.repeat(ce.ravel(), counts)).astype(np.float32),
        depth_m=sorted_pts[:, 2].astype(np.float32),
        counts=counts,
        starts=np.concatenate(([0], np.cumsum(counts)[:-1])),
    )


def subset(b: Binned, cells: np.ndarray, compact: bool = False) -> Binned:
    """The soundings of the listed (sorted) cells only, indexed over the same grid, or with
    `compact` over the listed cells alone (cell k of the result is cells[k])."""
    take = concat_ranges(b.starts[cells], b.counts[cells])
    if compact:
        counts = b.counts[cells]
        cell = np.repeat(np.arange(len(cells), dtype=np.int32), counts)
    else:
        counts = np.zeros_like(b.counts)
        counts[cells] = b.counts[cells]
        cell = b.cell[take]
    return Binned(
        order=b.order[take],
        cell=cell,
        dn_m=b.dn_m[take],
        de_m=b.de_m[take],
        depth_m=b.depth_m[take],
        counts=counts,
        starts=np.concatenate(([0], np.cumsum(counts)[:-1])),
    )


def _keep(b: Binned, mask: np.ndarray) -> Binned:
    """The soundings where mask (per sounding) holds, still sorted and indexed by cell."""
    counts = np.bincount(b.cell[mask], minlength=len(b.counts))
    return Binned(
        order=b.order[mask],
        cell=b.cell[mask],
        dn_m=b.dn_m[mask],
        de_m=b.de_m[mask],
        depth_m=b.depth_m[mask],
        counts=counts,
        starts=np.concatenate(([0], np.cumsum(counts)[:-1])),
    )


def concat_ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Concatenation of the ranges starts[k] .. starts[k] + counts[k], without a loop."""
    shift = np.repeat(starts - np.concatenate(([0], np.cumsum(counts)[:-1])), counts)
    return shift + np.arange(int(counts.sum()))


@dataclass
class OwnFit:
    """Each cell's plane from its own soundings alone, flat over the grid's cells: what a cell
    learns without its neighbours, so it is kept until new soundings land in that cell."""

    planes: np.ndarray  # (cells, 3)
    ok: np.ndarray  # (cells,) bool: it has a plane
    clear: np.ndarray  # (cells,) bool: one plane holds nearly all of its soundings
    tau_m: np.ndarray  # (cells,) its inlier threshold
    noise_m: np.ndarray  # (cells,) robust std of its soundings about its plane, NaN: no plane
    counts: np.ndarray  # (cells,) the soundings it was fitted on

    @classmethod
    def empty(cls, cells: int, tau_m: float) -> OwnFit:
        return cls(np.zeros((cells, 3)), np.zeros(cells, bool), np.zeros(cells, bool),
                   np.full(cells, tau_m), np.full(cells, np.nan), np.zeros(cells, np.int64))

    def update(self, cells: np.ndarray, new: OwnFit) -> None:
        """Take the listed cells' fits from `new` (a fit over the same grid)."""
        for name in ("planes", "ok", "clear", "tau_m", "noise_m", "counts"):
            getattr(self, name)[cells] = getattr(new, name)[cells]


@dataclass
class PlaneFit:
    """The plane grid and what the fit learnt on the way."""

    planes: np.ndarray  # (rows, cols, 3): depth at centre m, d depth/d north, d depth/d east
    own: np.ndarray  # (rows, cols) bool: the cell's plane was fitted on its own soundings
    lifted: np.ndarray  # (rows, cols) bool: its own plane sat above its neighbours' (a target)
    noise_m: float  # median of the trusted cells' noise: the survey's, for the report
    local_noise_m: np.ndarray  # (rows, cols): the median noise of the trusted cells around
    seabed_noise_m: np.ndarray  # (rows, cols): each trusted cell's own noise, NaN elsewhere


def plane_depth(planes_flat: np.ndarray, b: Binned) -> np.ndarray:
    """Depth (m) of each sorted sounding's own cell plane under it, float32."""
    p = planes_flat.astype(np.float32)
    # Soundings are sorted by cell, so repeating each cell's value is a gather in order.
    out = np.repeat(p[:, 1], b.counts) * b.dn_m
    out += np.repeat(p[:, 2], b.counts) * b.de_m
    out += np.repeat(p[:, 0], b.counts)
    return out


def _hypotheses(
    b: Binned, cells: np.ndarray, ids: np.ndarray, n: int, key: Key
) -> tuple[np.ndarray, np.ndarray]:
    """n planes (C, n, 3) per listed cell through random triples of its soundings, and a mask
    (C, n) of those that are usable (a real triangle, not steeper than MAX_SLOPE). ids: the
    cells' grid ids, whose draws they are."""
    pick = _draw(key, ids, b.starts[cells], b.counts[cells], (len(cells), n, 3))
    x, y, z = b.dn_m[pick], b.de_m[pick], b.depth_m[pick]
    ux, uy, uz = x[..., 1] - x[..., 0], y[..., 1] - y[..., 0], z[..., 1] - z[..., 0]
    vx, vy, vz = x[..., 2] - x[..., 0], y[..., 2] - y[..., 0], z[..., 2] - z[..., 0]
    # Normal of the triangle = u x v; its vertical part is twice the triangle's plan area.
    nz = ux * vy - uy * vx
    good = np.abs(nz) > 2.0 * MIN_TRIANGLE_M2
    nz = np.where(good, nz, 1.0)
    sn = -(uy * vz - uz * vy) / nz
    se = -(uz * vx - ux * vz) / nz
    good &= sn * sn + se * se <= MAX_SLOPE**2
    d0 = z[..., 0] - sn * x[..., 0] - se * y[..., 0]
    return np.stack([d0, sn, se], axis=-1), good


def _count(b: Binned, cells: np.ndarray, planes: np.ndarray, tau_m: np.ndarray) -> np.ndarray:
    """Score (C,) of one plane (C, 3) per listed cell on all of the cell's soundings: inliers
    (within the cell's tau_m, given per cell of the grid) less BELOW_PENALTY per sounding
    under the plane (see BELOW_PENALTY)."""
    flat = np.zeros((len(b.counts), 3))
    flat[cells] = planes
    r = b.depth_m - plane_depth(flat, b)
    tau = np.repeat(tau_m.astype(np.float32), b.counts)
    pts = (np.abs(r) < tau).astype(np.int8)
    pts[r > 2.0 * tau] = -BELOW_PENALTY
    per_cell = np.zeros(len(b.counts), dtype=np.int64)
    nonempty = np.flatnonzero(b.counts)
    if len(nonempty):
        per_cell[nonempty] = np.add.reduceat(pts, b.starts[nonempty], dtype=np.int64)
    return per_cell[cells]


def _ransac(
    b: Binned, cells: np.ndarray, tau_m: np.ndarray, key: Key
) -> tuple[np.ndarray, np.ndarray]:
    """Best plane (C, 3) for each listed cell, NaN where none qualified, and whether the cell
    was clear (C,): its best hypothesis held nearly all of the subsample. tau_m: per grid cell."""
    c = len(cells)
    hyp, good = _hypotheses(b, cells, cells, HYPOTHESES, key)
    ev = _draw((key[0], key[1] + 1), cells, b.starts[cells], b.counts[cells], (c, SCORE_POINTS))
    ex, ey, ez = b.dn_m[ev], b.de_m[ev], b.depth_m[ev]
    tau = tau_m[cells].astype(np.float32)[:, None]
    score = np.empty((HYPOTHESES, c), dtype=np.int64)
    res = np.empty((c, SCORE_POINTS), dtype=np.float32)
    # One hypothesis at a time for all cells: a (cells, points) block stays in cache, where the
    # full (cells, hypotheses, points) tensor is several times slower to stream through memory.
    d0_h, sn_h, se_h = (np.ascontiguousarray(hyp[..., k].T)[..., None] for k in range(3))
    for h in range(HYPOTHESES):
        np.multiply(ex, sn_h[h], out=res)
        res += ey * se_h[h]
        res += d0_h[h]
        res -= ez
        below = np.count_nonzero(res < -2.0 * tau, axis=1)
        np.abs(res, out=res)
        score[h] = np.count_nonzero(res < tau, axis=1) - BELOW_PENALTY * below
    score[~good.T] = -1
    best = np.argmax(score, axis=0)
    rows = np.arange(c)
    out = hyp[rows, best].astype(np.float64)
    top = score[best, rows]
    out[top < 3] = np.nan
    # Spikes past the seabed (UNDER_SEABED_M under the best plane) are left out of the share it
    # must hold: a few of them in a subsample of 32 would otherwise cost a bare cell its place
    # among the voters and trusted cells, and the neighbour check at a swath's edge, with few
    # voters left, then swings on them.
    far = np.count_nonzero(out[:, :1] + out[:, 1:2] * ex + out[:, 2:3] * ey - ez
                           < -UNDER_SEABED_M, axis=1)
    clear = top + BELOW_PENALTY * far >= CLEAR_FRACTION * (SCORE_POINTS - far)
    unclear = np.flatnonzero(~clear)
    if len(unclear):
        out[unclear] = _ransac_thorough(b, cells[unclear], tau_m, (key[0], key[1] + 2))
    return out, clear


def _ransac_thorough(b: Binned, cells: np.ndarray, tau_grid_m: np.ndarray, key: Key) -> np.ndarray:
    """RANSAC on all soundings of a few hard cells, best hypotheses polished: planes (C, 3)."""
    sub = subset(b, cells, compact=True)
    c = len(cells)
    local = np.arange(c)
    tau_m = tau_grid_m[cells]
    hyp, good = _hypotheses(sub, local, cells, THOROUGH_HYPOTHESES, key)
    hyp = hyp.astype(np.float64)
    score = np.stack([_count(sub, local, hyp[:, h], tau_m) for h in range(hyp.shape[1])])
    score[~good.T] = -1
    k = min(FINALISTS, hyp.shape[1])
    top = np.argpartition(-score, k - 1, axis=0)[:k]  # (k, C)
    final = np.full((k, c), -1, dtype=np.int64)
    planes = np.zeros((k, c, 3))
    for q in range(k):
        planes[q], ok = _refine(sub, hyp[local, top[q]], score[top[q], local] >= 3, tau_m, 0.0)
        final[q] = np.where(ok, _count(sub, local, planes[q], tau_m), -1)
    best = np.argmax(final, axis=0)
    out = planes[best, local]
    out[final[best, local] < 3] = np.nan
    return out


def _draw(
    key: Key, ids: np.ndarray, start: np.ndarray, count: np.ndarray, shape: tuple[int, ...]
) -> np.ndarray:
    """Random sounding indices, uniform within each cell's slice; cells along axis 0, each
    drawing from its own stream (see draws)."""
    extra = (1,) * (len(shape) - 1)
    u = uniform(key[0], key[1], ids, shape)
    k = (u * count.astype(np.float32).reshape(-1, *extra)).astype(np.int32)
    # float32 rounding can land exactly on count
    np.minimum(k, (count - 1).astype(np.int32).reshape(-1, *extra), out=k)
    return k + start.astype(np.int32).reshape(-1, *extra) if len(start) else k


def _refine(
    b: Binned, planes_flat: np.ndarray, cells_mask: np.ndarray, tau_m: np.ndarray,
    min_spread_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares planes on each masked cell's inliers (|residual| < its tau), all at once.

    Fits the correction to the current plane from summed normal equations, so the sums stay
    small and float32 soundings lose nothing. Returns the new flat planes and a mask of the
    cells whose fit held (enough inliers, spread in both directions).
    """
    r = b.depth_m - plane_depth(planes_flat, b)
    w = np.abs(r) < np.repeat(tau_m.astype(np.float32), b.counts)
    w &= np.repeat(cells_mask, b.counts)
    wf = w.astype(np.float32)
    x = b.dn_m * wf
    y = b.de_m * wf
    r *= wf
    terms = (wf, x, y, x * b.dn_m, x * b.de_m, y * b.de_m, r, r * b.dn_m, r * b.de_m)
    sums = np.zeros((9, len(b.counts)))
    nonempty = np.flatnonzero(b.counts)
    if len(nonempty):
        # float32 terms, float64 sums: a cell's hundreds of terms keep their precision. One
        # term at a time: a (9, N) block would be fresh memory, page faults and all, per call.
        for k, t in enumerate(terms):
            sums[k, nonempty] = np.add.reduceat(t, b.starts[nonempty], dtype=np.float64)
    n, sx, sy, sxx, sxy, syy, sr, srx, sry = sums
    ok = cells_mask & (n >= MIN_FIT_POINTS)
    nn = np.maximum(n, 1.0)
    # Spread of the inliers: the smaller eigenvalue of their plan covariance.
    cxx, cxy, cyy = sxx / nn - (sx / nn) ** 2, sxy / nn - sx * sy / nn**2, syy / nn - (sy / nn) ** 2
    lam_min = 0.5 * (cxx + cyy) - np.sqrt(0.25 * (cxx - cyy) ** 2 + cxy**2)
    ok &= lam_min >= min_spread_m**2
    idx = np.flatnonzero(ok)
    new = planes_flat.copy()
    if len(idx):
        a = np.empty((len(idx), 3, 3))
        a[:, 0, 0], a[:, 0, 1], a[:, 0, 2] = n[idx], sx[idx], sy[idx]
        a[:, 1, 0], a[:, 1, 1], a[:, 1, 2] = sx[idx], sxx[idx], sxy[idx]
        a[:, 2, 0], a[:, 2, 1], a[:, 2, 2] = sy[idx], sxy[idx], syy[idx]
        rhs = np.stack([sr[idx], srx[idx], sry[idx]], axis=1)
        new[idx] += np.linalg.solve(a, rhs[..., None])[..., 0]
    return new, ok


def _shifted(a: np.ndarray, di: int, dj: int, fill: float | bool) -> np.ndarray:
    """a[i + di, j + dj] at every (i, j), `fill` beyond the edges."""
    rows, cols = a.shape[:2]
    out = np.full_like(a, fill)
    if abs(di) >= rows or abs(dj) >= cols:
        return out
    src_i = slice(max(di, 0), rows + min(di, 0))
    dst_i = slice(max(-di, 0), rows + min(-di, 0))
    src_j = slice(max(dj, 0), cols + min(dj, 0))
    dst_j = slice(max(-dj, 0), cols + min(-dj, 0))
    out[dst_i, dst_j] = a[src_i, src_j]
    return out


def fill_planes(planes: np.ndarray, valid: np.ndarray, cell_m: float) -> np.ndarray:
    """Give every invalid cell a plane from its valid neighbours, growing one ring at a time.

    A new cell's slope is the mean of its 8-neighbours' slopes; its depth is what their planes
    say at the midpoints between the centres, carried back to its centre along that slope.
    Extending each neighbour's plane to the centre instead would be off by curvature x d^2 / 2
    (10 cm over a cell on a 5 m hill of 25 m sigma): the midpoint values, as in lifted_cells,
    are exact on any locally quadratic seabed seen from both sides. With no valid cell at all
    the planes are left as they are.
    """
    out = planes.copy()
    have = valid.copy()
    offsets = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    while not have.all():
        mid = np.zeros(have.shape)  # sum of the neighbours' depths at the midpoints
        half = np.zeros((*have.shape, 2))  # sum of the centre-to-midpoint offsets
        slope = np.zeros((*have.shape, 2))
        cnt = np.zeros(have.shape)
        for di, dj in offsets:
            nb = _shifted(out, di, dj, 0.0)
            ok = _shifted(have, di, dj, False)
            hn, he = 0.5 * di * cell_m, 0.5 * dj * cell_m
            mid += np.where(ok, nb[..., 0] - nb[..., 1] * hn - nb[..., 2] * he, 0.0)
            half += np.where(ok[..., None], [hn, he], 0.0)
            slope += np.where(ok[..., None], nb[..., 1:], 0.0)
            cnt += ok
        new = ~have & (cnt > 0)
        if not new.any():
            break
        k = cnt[new][:, None]
        s_mean = slope[new] / k
        depth = mid[new] / k[:, 0] - np.sum(s_mean * half[new] / k, axis=1)
        out[new] = np.column_stack([depth, s_mean])
        have |= new
    return out


def lifted_cells(
    planes: np.ndarray, valid: np.ndarray, voters: np.ndarray, cell_m: float, lift_m: float
) -> np.ndarray:
    """Valid cells whose plane sits more than lift_m above what their neighbours' planes say.

    Each voter within NEIGHBOUR_RADIUS votes with the depth difference of the two planes at the
    midpoint of the two centres; a cell whose median vote says it is shallower by more than
    lift_m is a target's top, not the seabed. Cells found stop voting and the check repeats,
    so a large target is peeled from its rim inwards. Only "too shallow" is tested: targets
    stand above the seabed, and a cell beside a target must not be blamed for its height.
    """
    lifted = np.zeros_like(valid)
    r = NEIGHBOUR_RADIUS
    offsets = [(di, dj) for di in range(-r, r + 1) for dj in range(-r, r + 1) if di or dj]
    for _ in range(MAX_PEEL_PASSES):
        live = voters & ~lifted
        votes = np.full((len(offsets), *valid.shape), np.nan)
        for k, (di, dj) in enumerate(offsets):
            nb = _shifted(planes, di, dj, 0.0)
            ok = _shifted(live, di, dj, False)
            hn, he = 0.5 * di * cell_m, 0.5 * dj * cell_m
            own_mid = planes[..., 0] + planes[..., 1] * hn + planes[..., 2] * he
            nb_mid = nb[..., 0] - nb[..., 1] * hn - nb[..., 2] * he
            votes[k] = np.where(ok, nb_mid - own_mid, np.nan)
        enough = valid & ~lifted & (np.count_nonzero(~np.isnan(votes), axis=0) >= MIN_NEIGHBOURS)
        new = np.zeros_like(valid)
        if enough.any():
            new[enough] = _nanmedian(votes[:, enough]) > lift_m
        if not new.any():
            break
        lifted |= new
    return lifted


def _agrees(planes: np.ndarray, prior: np.ndarray, cell_m: float, tol_m: float) -> np.ndarray:
    """Cells where two plane grids (rows, cols, 3) differ by at most tol_m anywhere in the cell."""
    d = np.abs(planes - prior)
    return d[..., 0] + 0.5 * cell_m * (d[..., 1] + d[..., 2]) <= tol_m


def _nanmedian(v: np.ndarray) -> np.ndarray:
    """Median over axis 0 ignoring NaN, for columns that hold at least one number (np.nanmedian
    is several times slower along a short axis, and warns on the columns it is not given)."""
    s = np.sort(v, axis=0)  # NaN sorts last
    k = np.count_nonzero(~np.isnan(v), axis=0)
    cols = np.arange(v.shape[1])
    lo = s[(k - 1) // 2, cols]
    hi = s[k // 2, cols]
    return 0.5 * (lo + hi)




def fit_own(b: Binned, cells: np.ndarray, min_target_height_m: float, cell_m: float,
            seed: int) -> OwnFit:
    """Each listed cell's plane on its own soundings (cells with at least MIN_FIT_POINTS).

    First with the coarse threshold, half the minimum target height (nothing that close to the
    seabed can be a target, and a target's top is far outside), which measures the cell's
    noise; then with INLIER_SIGMAS of that noise, tight enough that a plane halfway between a
    low target's top and the seabed cannot win, and refined by least squares.
    """
    tau0 = 0.5 * min_target_height_m
    spread = 0.1 * cell_m
    out = OwnFit.empty(len(b.counts), tau0)
    out.counts[cells] = b.counts[cells]
    cells = cells[b.counts[cells] >= MIN_FIT_POINTS]
    if not len(cells):
        return out
    first, _, ok = _fit(b, cells, out.tau_m, spread, 1, (seed, FIRST))
    noise = _cell_noise(b, first, ok, cells, (seed, NOISE_FIRST))
    out.tau_m[cells] = np.where(ok[cells], np.clip(INLIER_SIGMAS * noise, MIN_INLIER_M, tau0),
                                tau0)
    flat, clear, ok = _fit(b, cells, out.tau_m, spread, 0, (seed, FINAL))
    for _ in range(REFINE_PASSES):
        flat, ok = _refine(b, flat, ok, out.tau_m, spread)
    out.planes[cells], out.ok[cells] = flat[cells], ok[cells]
    out.clear[cells] = clear[cells] & ok[cells]
    out.noise_m[cells] = np.where(ok[cells], _cell_noise(b, flat, ok, cells, (seed, NOISE_FINAL)),
                                  np.nan)
    return out


# A refitted cell's plane, kept with what it came from (its prediction, threshold and count).
RefitCache = dict[int, tuple[bytes, np.ndarray, bool]]


def settle(grid: Grid, own: OwnFit, soundings_of: Callable[[np.ndarray], Binned],
           min_target_height_m: float, seed: int, cache: RefitCache | None = None) -> PlaneFit:
    """The plane grid from every cell's own fit, checked against its neighbours, the rest
    filled in. soundings_of(cells): the soundings of those (sorted) cells, over the grid.

    Trusted cells are clear (bare seabed: one plane holds nearly all soundings) and not lifted
    above their neighbours. Every other cell is checked against the plane its trusted
    neighbours predict: its own plane stays if it agrees over the whole cell; otherwise it is
    refitted on its soundings near the prediction (the seabed beside a target), and a cell
    left with too few takes the prediction itself. Only the refitted cells' soundings are read,
    and with a `cache` only those of cells whose prediction, threshold or count changed since
    (a refit depends on those alone, so what the cache gives is what a refit would).
    """
    shape = (grid.rows, grid.cols)
    tau0 = 0.5 * min_target_height_m
    spread = 0.1 * grid.cell_m
    planes = own.planes.reshape(*shape, 3)
    valid_own = own.ok.reshape(shape)
    clear = own.clear.reshape(shape)
    lift = LIFT_FRACTION * min_target_height_m
    lifted = lifted_cells(planes, valid_own, clear, grid.cell_m, lift)
    trusted = clear & ~lifted
    if not trusted.any():
        trusted = valid_own & ~lifted
    prior = fill_planes(planes, trusted, grid.cell_m)
    agree = valid_own & ~trusted & ~lifted & _agrees(planes, prior, grid.cell_m, lift)
    redo = valid_own & ~trusted & ~agree
    good = np.zeros(shape, dtype=bool)
    if redo.any():
        # RANSAC again on the soundings near the prediction only, and only those may be
        # inliers afterwards: re-selecting freely around a moving plane would let a target
        # that covers most of the cell, or its walls, pull the plane up.
        cells = np.flatnonzero(redo.ravel())
        flat_prior = prior.reshape(-1, 3)
        f = flat_prior.copy()
        ok1 = np.zeros(len(f), dtype=bool)
        keys = {int(c): np.concatenate([flat_prior[c], [own.tau_m[c], own.counts[c]]]).tobytes()
                for c in cells}
        known = cache if cache is not None else {}
        hit = np.array([c in known and known[c][0] == keys[c] for c in cells.tolist()], bool)
        for c in cells[hit].tolist():
            f[c], ok1[c] = known[c][1], known[c][2]
        todo = cells[~hit]
        if len(todo):
            sub = soundings_of(todo)
            near = np.abs(sub.depth_m - plane_depth(flat_prior, sub)) < tau0
            sub = _keep(sub, near)
            have = todo[sub.counts[todo] >= MIN_FIT_POINTS]
            mine = np.zeros(len(f), dtype=bool)
            if len(have):
                best = _ransac_thorough(sub, have, own.tau_m, (seed, REDO))
                found = ~np.isnan(best[:, 0])
                f[have[found]] = best[found]
                mine[have[found]] = True
            g = f.copy()
            for _ in range(REFINE_PASSES):
                g, mine = _refine(sub, g, mine, own.tau_m, spread)
            f[todo], ok1[todo] = g[todo], mine[todo]
            if cache is not None:
                for c in todo.tolist():
                    cache[c] = (keys[c], f[c].copy(), bool(ok1[c]))
        # A few soundings in a corner beside a target fix a plane's tilt worse than the
        # neighbours do: the refit may only adjust the prediction, not overrule it.
        refit = f.reshape(*shape, 3)
        good = ok1.reshape(shape) & _agrees(refit, prior, grid.cell_m, lift)
        planes = np.where(good[..., None], refit, planes)
    valid = trusted | agree | good
    noise = own.noise_m.reshape(shape)
    seabed_noise = np.where(trusted & np.isfinite(noise), noise, np.nan)
    overall = (float(np.nanmedian(seabed_noise)) if np.isfinite(seabed_noise).any()
               else tau0 / 3.0)
    if trusted.any():
        planes = np.where(valid[..., None], planes, prior)
    else:  # no cell to trust: a flat seabed at the cells' median depth, if any has a plane
        planes = np.zeros((*shape, 3))
        if own.ok.any():
            planes[..., 0] = float(np.median(own.planes[own.ok, 0]))
    return PlaneFit(planes=planes, own=valid, lifted=lifted, noise_m=overall,
                    local_noise_m=local_noise(seabed_noise, overall), seabed_noise_m=seabed_noise)


def local_noise(noise: np.ndarray, fallback_m: float) -> np.ndarray:
    """(rows, cols): the median noise of the cells within NEIGHBOUR_RADIUS that have one (NaN:
    none), widening the block until some do; fallback_m where the whole grid has none."""
    out = np.full(noise.shape, np.nan)
    for radius in (NEIGHBOUR_RADIUS, 2 * NEIGHBOUR_RADIUS, 4 * NEIGHBOUR_RADIUS):
        if not np.isnan(out).any():
            break
        offsets = [(di, dj) for di in range(-radius, radius + 1)
                   for dj in range(-radius, radius + 1)]
        votes = np.stack([_shifted(noise, di, dj, np.nan) for di, dj in offsets])
        todo = np.isnan(out) & (np.count_nonzero(~np.isnan(votes), axis=0) > 0)
        if todo.any():
            out[todo] = _nanmedian(votes[:, todo])
    out[np.isnan(out)] = fallback_m
    return out


def _fit(
    b: Binned,
    cells: np.ndarray,
    tau_m: np.ndarray,
    min_spread_m: float,
    passes: int,
    key: Key,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RANSAC then `passes` least-squares refinements of the listed cells (tau_m per cell).

    Returns flat planes (cells, 3), whether each cell was clear and whether it has a plane.
    """
    flat = np.zeros((len(b.counts), 3))
    ok = np.zeros(len(b.counts), dtype=bool)
    clear = np.zeros(len(b.counts), dtype=bool)
    if len(cells):
        best, clear[cells] = _ransac(b, cells, tau_m, key)
        found = ~np.isnan(best[:, 0])
        flat[cells[found]] = best[found]
        ok[cells[found]] = True
    for _ in range(passes):
        flat, ok = _refine(b, flat, ok, tau_m, min_spread_m)
    return flat, clear, ok


def _cell_noise(b: Binned, flat: np.ndarray, ok: np.ndarray, cells: np.ndarray,
                key: Key) -> np.ndarray:
    """Robust std (1.4826 MAD) per listed cell of NOISE_POINTS soundings about its plane."""
    pick = _draw(key, cells, b.starts[cells], b.counts[cells], (len(cells), NOISE_POINTS))
    p = flat[cells][:, None, :]
    r = b.depth_m[pick] - (p[..., 0] + p[..., 1] * b.dn_m[pick] + p[..., 2] * b.de_m[pick])
    noise = 1.4826 * np.median(np.abs(r), axis=1)
    return np.where(ok[cells], np.maximum(noise, 1e-4), np.nan)
