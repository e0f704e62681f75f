"""Random draws that belong to a cell: uniform numbers from a counter-based hash of (seed,
stream, cell, draw), so that a cell's RANSAC depends on its own soundings only. A cell fitted
alone, in a batch, or again when new pings arrive gets the same hypotheses from the same
soundings, and a grid updated as pings come equals one fitted at the end.
"""

from __future__ import annotations

import numpy as np

# SplitMix64's constants (Steele, Lea and Flood 2014): a bijective 64-bit mixer whose output
# passes BigCrush even on consecutive counters.
_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_STREAM = np.uint64(0xD1B54A32D192ED03)
_CELL = np.uint64(0xAEF17502108EF2D9)


def _mix(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def uniform(seed: int, stream: int, cells: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """float32 draws in [0, 1) of `shape`, whose first axis runs over `cells` (cell ids): the
    draws of cell c are the same whichever other cells are drawn with it."""
    cells = np.asarray(cells, dtype=np.uint64)
    per = int(np.prod(shape[1:], dtype=np.int64)) if len(shape) > 1 else 1
    with np.errstate(over="ignore"):
        key = _mix(np.uint64(seed) * _GAMMA + np.uint64(stream) * _STREAM)
        base = _mix(key ^ (cells * _CELL))
        counter = np.arange(per, dtype=np.uint64) * _GAMMA
        z = _mix(base[:, None] + counter[None, :])
    # The top 24 bits: every float32 in [0, 1) on a 2^-24 grid, never 1.0 itself.
    return ((z >> np.uint64(40)).astype(np.float32) * np.float32(2.0**-24)).reshape(shape)
