"""The passes over each cell told apart by the soundings' arrival, so that the steady bias of
one pass (a sound-speed error's smile) is neither taken for seabed noise nor its offset sheet
for an object standing on the seabed.

A wrong sound speed bends every beam of a ping and stretches its range by one rule, so a pass's
soundings lie on a smooth surface of their own, lifted or dropped by an amount that depends on
the beam angle alone: the smile. Where two swaths overlap, the same seabed is seen at two beam
angles, as two sheets a few tenths of a metre apart, each as smooth as the seabed itself. About
one plane their offset reads as noise; about each pass's own offset in the cell it is gone, and
what is left is the range noise and the seabed's texture, the same for both (it is one seabed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# A cell's soundings, in arrival order, belong to one pass while they come at most a ping or
# two apart; the next pass over the cell comes a lane later, a hundred pings or more. A gap
# longer than this many pings' worth of soundings starts a new pass.
PASS_GAP_PINGS = 20
# Consecutive soundings of one ping in a cell are adjacent beams, a missed return or two apart;
# longer gaps run from one ping to the next, and their median is a ping's worth of soundings.
SAME_PING_GAP = 4
# A pass has an offset in a cell only with this many seabed soundings there (its median is
# then good to some 0.6 sigma); fewer, and it is taken as on the plane.
MIN_PASS_POINTS = 5
# Noise about one plane may exceed the noise about each pass's own offset by this factor
# before the excess is put down to a systematic bias: the two differ by some 5 % on clean
# surveys (sampling, the median of a few soundings per pass taken out), and a pass offset
# below this (under two thirds of a sigma, in quadrature) makes no sheet worth a word.
SMILE_ALLOWANCE = 1.2
# A pass's offset counts as a sheet of its own when it exceeds this many sigmas of the noise
# about the passes: the seabed's texture and a target's low walls shift a pass's median by a
# few centimetres at most, while a smile's sheet stands 0.2-0.5 m off at 5 m/s.
SHEET_SIGMAS = 3.0


@dataclass(frozen=True)
class PassView:
    """A block of cells seen pass by pass."""

    offset_m: np.ndarray  # (n,) height above the plane of each sounding's pass in its cell
    noise_m: float  # median over the seabed cells of the noise about each pass's offset
    inflation: float  # median noise about the plane alone over noise_m (1 where unknown)

    def sheet_offset_m(self) -> np.ndarray:
        """(n,) each sounding's pass offset where it is a sheet of its own, else 0."""
        return np.where(np.abs(self.offset_m) > SHEET_SIGMAS * self.noise_m, self.offset_m, 0.0)


def pass_labels(cell: np.ndarray, arrival: np.ndarray) -> np.ndarray:
    """Which pass (0, 1, ...) over a block of cells each sounding is from (sorted by cell,
    arrival order within): passes are runs of the block's arrivals with no gap longer than
    PASS_GAP_PINGS pings' worth of soundings, a ping's worth measured in the cells."""
    if not len(cell):
        return np.zeros(0, dtype=np.int64)
    within = np.diff(arrival)[np.diff(cell) == 0]
    between_pings = within[within > SAME_PING_GAP]
    ping = float(np.median(between_pings)) if len(between_pings) else float(SAME_PING_GAP)
    when = np.sort(arrival)
    starts = when[1:][np.diff(when) > PASS_GAP_PINGS * ping]
    return np.searchsorted(starts, arrival, side="right").astype(np.int64)


def _medians(labels: np.ndarray, values: np.ndarray, groups: int) -> tuple[np.ndarray, np.ndarray]:
    """Median of `values` per label (NaN for none) and how many each label holds."""
    order = np.lexsort((values, labels))
    counts = np.bincount(labels, minlength=groups)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    have = counts > 0
    lo = starts + (counts - 1) // 2
    hi = starts + counts // 2
    out = np.full(groups, np.nan)
    v = values[order]
    out[have] = 0.5 * (v[lo[have]] + v[hi[have]])
    return out, counts


def view(cell: np.ndarray, arrival: np.ndarray, height_m: np.ndarray, seabed: np.ndarray,
         seabed_cells: np.ndarray, fallback_m: float) -> PassView:
    """The passes over a block: cell, arrival, height above the cell's plane per sounding
    (sorted by cell, arrival order within); `seabed` marks the soundings that may be seabed
    (under the candidate threshold), `seabed_cells` the cells whose noise counts (the trusted
    ones, as in the plane fit's local noise). With none of those, the noise is fallback_m and
    nothing is inflated.

    A pass's offset in a cell is the median height of its seabed soundings there; where it
    has too few (a sheet lifted past the candidate threshold, or a target over the cell), the
    median over all its seabed soundings in the block: the smile changes little over a block,
    an object's top is not the seabed.
    """
    h = np.asarray(height_m, dtype=np.float64)
    off = np.zeros(len(h))
    if not len(h):
        return PassView(off, fallback_m, 1.0)
    passes = pass_labels(cell, arrival)
    _, local = np.unique(cell, return_inverse=True)
    group = local * (int(passes.max()) + 1) + passes  # one per pass over each cell
    groups = int(group.max()) + 1
    here, n_here = _medians(group[seabed], h[seabed], groups)
    wide, n_wide = _medians(passes[seabed], h[seabed], int(passes.max()) + 1)
    wide = np.where(n_wide >= MIN_PASS_POINTS, wide, 0.0)
    off = np.where(n_here[group] >= MIN_PASS_POINTS, here[group], wide[passes])
    plain, about = [], []
    for c in np.unique(cell[np.isin(cell, seabed_cells)]):
        m = cell == c
        plain.append(1.4826 * float(np.median(np.abs(h[m]))))
        about.append(1.4826 * float(np.median(np.abs(h[m] - off[m]))))
    if not about or np.median(about) <= 0.0:
        return PassView(off, fallback_m, 1.0)
    noise = float(np.median(about))
    return PassView(off, noise, float(np.median(plain)) / noise)
