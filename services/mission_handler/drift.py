"""The navigation's drift since the survey, estimated from targets seen again: a Kalman filter
on one shift (what the survey placed at p is now at p + shift), with the same variance in
both axes.

Between sightings the shift wanders as the navigation's own stated variance grows (its
increments are taken to be independent of what went before, as a random walk's are); each
target seen again measures the shift with the detector's precision. A constant scale error
or heading bias moves nothing here: it distorts the map the same way at every visit.
"""

from __future__ import annotations

import math

from schemas.mission import DriftState

# How precisely one sighting measures the shift: the box centre of a target seen again from
# one line, against the survey's, each good to a fraction of a metre (1-sigma, per axis).
SIGHTING_SIGMA_M = 0.5


def start(nav_sigma_m: float) -> DriftState:
    """At the survey's end: no shift yet, as uncertain as the navigation says it has become
    over the survey (a target found at its start has drifted most since)."""
    variance = nav_sigma_m**2
    return DriftState(shift_m=(0.0, 0.0), variance_m2=variance, nav_variance_m2=variance)


def predict(state: DriftState, nav_sigma_m: float) -> None:
    """The shift, as uncertain as the navigation's growth since the last prediction makes it."""
    nav_variance = nav_sigma_m**2
    state.variance_m2 += max(nav_variance - state.nav_variance_m2, 0.0)
    state.nav_variance_m2 = max(nav_variance, state.nav_variance_m2)


def update(state: DriftState, measured_m: tuple[float, float],
           sigma_m: float = SIGHTING_SIGMA_M) -> tuple[float, float]:
    """Take one measured shift; returns the innovation (measured - predicted), m."""
    gain = state.variance_m2 / (state.variance_m2 + sigma_m**2)
    dn = measured_m[0] - state.shift_m[0]
    de = measured_m[1] - state.shift_m[1]
    state.shift_m = (state.shift_m[0] + gain * dn, state.shift_m[1] + gain * de)
    state.variance_m2 *= 1.0 - gain
    state.updates += 1
    return (dn, de)


def sigma_m(state: DriftState) -> float:
    return math.sqrt(state.variance_m2)
