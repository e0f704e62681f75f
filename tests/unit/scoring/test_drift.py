"""The navigation's drift against the truth, from the report's rows: its largest, its last,
and the last as a share of the distance the vehicle really travelled."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scoring.tracks import Track, drift
from tests.helpers.reports import flat_world, report, rows_along

WORLD = flat_world()


@settings(max_examples=50, deadline=None)
@given(rate=st.floats(0.0, 0.05), bearing=st.floats(0.0, 2 * math.pi),
       legs=st.lists(st.tuples(st.floats(-100, 200), st.floats(-100, 200)), min_size=2,
                     max_size=6), wobble=st.floats(0.0, 3.0))
def test_drift_figures_come_out_of_the_rows(rate, bearing, legs, wobble):
    waypoints = [(n, e, 8.0) for n, e in legs]
    rows = rows_along(waypoints)
    if len(rows) < 3:
        return
    t = rows[:, 0]
    # Drifting steadily along a bearing, with a bump of `wobble` m a third of the way through.
    bump = wobble * np.exp(-((t - t[-1] / 3) / 5.0) ** 2)
    size = rate * t + bump
    err = lambda r: np.column_stack([size * math.cos(bearing), size * math.sin(bearing)])  # noqa: E731
    d = drift(Track.of(report(WORLD, rows, nav_error=err)))
    length = float(np.hypot(np.diff(rows[:, 1]), np.diff(rows[:, 2])).sum())
    assert abs(d.max_m - size.max()) < 1e-6
    assert abs(d.final_m - size[-1]) < 1e-6
    assert abs(d.distance_m - length) < 1e-6
    if length > 0:
        assert abs(d.final_pct_of_distance - 100 * size[-1] / length) < 1e-6


def test_the_error_is_interpolated_between_rows_and_none_without_navigation():
    rows = rows_along([(0.0, 0.0, 8.0), (0.0, 150.0, 8.0)])
    err = lambda r: np.column_stack([0.1 * r[:, 0], np.zeros(len(r))])  # noqa: E731
    track = Track.of(report(WORLD, rows, nav_error=err))
    assert abs(track.nav_error_at(12.5) - 1.25) < 1e-9
    bare = Track.of(report(WORLD, rows, navigation=False))
    assert drift(bare) is None and bare.nav_error_at(12.5) == 0.0
