"""The drift estimate: a Kalman filter on one shift, fed by targets seen again."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from services.mission_handler import drift

pytestmark = pytest.mark.unit


@settings(max_examples=50, deadline=None)
@given(fn=st.floats(-3, 3), fe=st.floats(-3, 3), seed=st.integers(0, 2**31),
       nav_sigma=st.floats(1.0, 20.0))
def test_the_estimate_converges_to_an_injected_drift(fn, fe, seed, nav_sigma):
    """A drift within three of the navigation's stated sigmas (what the prior allows)."""
    dn, de = fn * nav_sigma, fe * nav_sigma
    rng = np.random.default_rng(seed)
    state = drift.start(nav_sigma)
    noise = drift.SIGHTING_SIGMA_M
    errors = []
    for _ in range(12):
        z = (dn + rng.normal(0, noise), de + rng.normal(0, noise))
        drift.update(state, z)
        errors.append(math.dist(state.shift_m, (dn, de)))
    # After a dozen sightings the estimate is within a few of their noise over sqrt(12), and
    # what is left of the prior's pull towards no drift...
    pull = (noise**2 / nav_sigma**2) / (12 + noise**2 / nav_sigma**2) * math.hypot(dn, de)
    assert errors[-1] < 4.5 * noise / math.sqrt(12) + pull
    # ...and it says so: its sigma is about the noise over sqrt(n), not what it started at.
    assert drift.sigma_m(state) < 1.5 * noise / math.sqrt(12)
    assert state.updates == 12


@given(sigmas=st.lists(st.floats(0.0, 30.0), min_size=2, max_size=20))
def test_between_sightings_the_uncertainty_grows_as_the_navigation_says_and_never_shrinks(
        sigmas):
    state = drift.start(sigmas[0])
    before = drift.sigma_m(state)
    for s in sigmas[1:]:
        drift.predict(state, s)
        assert drift.sigma_m(state) >= before - 1e-12
        before = drift.sigma_m(state)
    # Growth of the navigation's stated variance is what was added, no more.
    assert state.variance_m2 == pytest.approx(max(sigmas) ** 2, rel=1e-9, abs=1e-9)


def test_one_sighting_moves_the_estimate_most_of_the_way_when_it_is_far_more_precise():
    state = drift.start(10.0)
    drift.update(state, (5.0, -3.0))
    assert math.dist(state.shift_m, (5.0, -3.0)) < 0.05 * math.hypot(5.0, -3.0)
