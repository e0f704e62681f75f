"""The passes over a block of cells told apart by arrival (services/detector/passes.py), and
the store's arrival numbers they come from: a pass's steady offset is its own, not noise."""

from __future__ import annotations

import numpy as np

from services.detector.passes import pass_labels, view
from services.detector.planes import Grid
from services.detector.store import CellStore


def two_passes(offset_m: float, noise_m: float, seed: int = 1):
    """Four cells seen by two passes of 40 pings, 200 beams a ping, 6 beams of each ping in
    each cell; the second pass a lane (300 pings) after the first and `offset_m` above it."""
    rng = np.random.default_rng(seed)
    cell, arrival, height = [], [], []
    for first_ping, lift in ((0, 0.0), (340, offset_m)):
        for ping in range(first_ping, first_ping + 40):
            for c in range(4):
                beams = ping * 200 + 30 * c + np.arange(6)
                cell += [c] * 6
                arrival += beams.tolist()
                height += (lift + rng.normal(0.0, noise_m, 6)).tolist()
    cell, arrival, height = map(np.asarray, (cell, arrival, height))
    order = np.lexsort((arrival, cell))
    return cell[order], arrival[order], height[order]


def test_a_lane_later_is_another_pass_and_the_next_ping_is_not():
    cell, arrival, _ = two_passes(0.0, 0.05)
    labels = pass_labels(cell, arrival)
    assert len(np.unique(labels)) == 2
    assert np.array_equal(labels, (arrival >= 340 * 200).astype(int))


def test_an_offset_pass_is_no_noise_and_a_sheet_of_its_own():
    cell, arrival, height = two_passes(0.3, 0.05)
    seen = view(cell, arrival, height, height < 0.5, np.arange(4), 1.0)
    assert abs(seen.noise_m - 0.05) < 0.01
    assert seen.inflation > 2.0
    second = arrival >= 340 * 200
    sheet = seen.sheet_offset_m()
    assert np.all(np.abs(sheet[second] - 0.3) < 0.03) and np.all(sheet[~second] == 0.0)


def test_passes_that_agree_make_no_sheet_and_no_inflation():
    cell, arrival, height = two_passes(0.0, 0.05)
    seen = view(cell, arrival, height, height < 0.5, np.arange(4), 1.0)
    assert abs(seen.inflation - 1.0) < 0.1
    assert not seen.sheet_offset_m().any()


def test_the_store_keeps_each_soundings_arrival_across_batches_and_merges():
    grid = Grid.covering(np.zeros(2), np.array([10.0, 10.0]), 5.0)
    store = CellStore(grid)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-8, 18, (500, 2)), rng.uniform(20, 30, 500)])
    pts[7] = np.nan  # dropped, but counted as arrived
    for lo in range(0, 500, 37):
        store.add(pts[lo:lo + 37])
    cells = np.flatnonzero(store.counts)
    b, got, arrival = store.gather_arrivals(cells)
    np.testing.assert_array_equal(got, pts[arrival])
    assert np.all(np.diff(arrival)[np.diff(b.cell) == 0] > 0)
    assert len(arrival) == len(store) and 7 not in arrival
