"""The vehicle's own navigation against the truth it cannot see, and the ocean that moves the
truth: no bus, no frontseat."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.scenario import Navigation, Ocean, Tide, VehicleSpec
from sim_frontseat.navigation import DeadReckoning
from sim_frontseat.protocol.envelope import Command
from sim_frontseat.vehicle import Vehicle, VehicleState
from tests.helpers.budget import examples

DT_S = 0.1


def run_straight(nav: Navigation, distance_m: float, heading_rad: float, speed_mps: float = 1.5,
                 seed: int = 1):
    """Truth moving straight at `speed_mps` over ground along `heading_rad` (a current
    included in it); the estimator stepped along. Returns (truth, estimate, sigmas, the
    distance over ground at each step)."""
    truth = VehicleState(0.0, 0.0, 10.0, heading_rad, surge_mps=speed_mps)
    vn, ve = speed_mps * math.cos(heading_rad), speed_mps * math.sin(heading_rad)
    dr = DeadReckoning(nav, seed, truth, (vn, ve))
    sigmas, travelled = [], []
    steps = round(distance_m / speed_mps / DT_S)
    for k in range(1, steps + 1):
        after = VehicleState(vn * k * DT_S, ve * k * DT_S, 10.0, heading_rad,
                             surge_mps=speed_mps)
        est = dr.step(truth, after, (vn, ve), DT_S)
        truth = after
        sigmas.append(est.sigma_m)
        travelled.append(speed_mps * k * DT_S)
    return truth, dr.estimate, np.array(sigmas), np.array(travelled)


@examples(12)
@given(bias_deg=st.floats(-10, 10), heading=st.floats(0, 2 * math.pi),
       walk=st.floats(0.0, 0.05), seed=st.integers(0, 1000))
def test_a_heading_bias_puts_a_straight_run_off_sideways_by_d_sin_b(bias_deg, heading, walk,
                                                                    seed):
    nav = Navigation(heading_bias=bias_deg, random_walk=walk)
    truth, est, _, _ = run_straight(nav, 1000.0, heading, seed=seed)
    distance = math.hypot(truth.north_m, truth.east_m)  # 1 km, to a step
    err_n, err_e = est.state.north_m - truth.north_m, est.state.east_m - truth.east_m
    # Sideways (to starboard of the true track) and along it.
    across = -err_n * math.sin(heading) + err_e * math.cos(heading)
    along = err_n * math.cos(heading) + err_e * math.sin(heading)
    b = math.radians(bias_deg)
    # The random walk's spread after the run, per axis: rw sqrt(t); five of it, and a mm.
    spread = 5 * walk * math.sqrt(distance / 1.5) + 1e-3
    assert across == pytest.approx(distance * math.sin(b), abs=spread)
    assert along == pytest.approx(distance * (math.cos(b) - 1.0), abs=spread)
    # Its heading reads the bias high, whatever the truth.
    assert math.remainder(est.state.heading_rad - heading - b, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(scale=st.floats(-0.05, 0.05), bias_deg=st.floats(-5, 5), heading=st.floats(0, 6.28),
       current=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))
def test_scale_and_bias_distort_the_map_the_same_whatever_the_path(scale, bias_deg, heading,
                                                                   current):
    """p_est = p0 + (1+s) R(b) (p - p0): along any wiggly path through the water (a current
    included), the estimate is that one map of the truth, so a place revisited is estimated
    where it was."""
    nav = Navigation(velocity_scale_error=scale, heading_bias=bias_deg)
    v = Vehicle(VehicleSpec(), VehicleState(5.0, -3.0, 10.0, heading, surge_mps=1.5),
                Ocean(current=current))
    dr = DeadReckoning(nav, 3, v.state, v.ground_velocity_mps(0.0))
    t = 0.0
    for k in range(1500):
        before = v.state
        turn = 1.0 if (k // 300) % 2 else -1.0  # S-turns
        v.step(Command((v.state.heading_rad + turn) % (2 * math.pi), 10.0, 1.5), DT_S, t)
        t += DT_S
        dr.step(before, v.state, v.ground_velocity_mps(t), DT_S)
    b = math.radians(bias_deg)
    dn, de = v.state.north_m - 5.0, v.state.east_m + 3.0
    expect_n = 5.0 + (1 + scale) * (dn * math.cos(b) - de * math.sin(b))
    expect_e = -3.0 + (1 + scale) * (dn * math.sin(b) + de * math.cos(b))
    est = dr.estimate.state
    assert (est.north_m, est.east_m) == pytest.approx((expect_n, expect_e), abs=1e-6)
    # Its measured velocity over ground is the true one, read the same way.
    vn, ve = v.ground_velocity_mps(t)
    assert dr.estimate.velocity_north_mps == pytest.approx(
        (1 + scale) * (vn * math.cos(b) - ve * math.sin(b)), abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(scale=st.integers(-500, 500).map(lambda k: k / 1e4),
       bias_deg=st.integers(-500, 500).map(lambda k: k / 100),
       walk=st.integers(0, 100).map(lambda k: k / 1000))
def test_the_stated_sigma_grows_with_distance_and_covers_the_systematic_error(scale, bias_deg,
                                                                             walk):
    nav = Navigation(velocity_scale_error=scale, heading_bias=bias_deg, random_walk=walk)
    _, _, sigmas, travelled = run_straight(nav, 600.0, 0.7)
    if nav.perfect:
        assert sigmas.max() == 0.0
        return
    assert np.all(np.diff(sigmas) > 0.0)  # never shrinks while it travels
    # Twice as far, the distance-bound part of it twice as large.
    half = len(sigmas) // 2 - 1
    sys_half = math.sqrt(max(sigmas[half] ** 2 - walk**2 * travelled[half] / 1.5, 0.0))
    sys_end = math.sqrt(max(sigmas[-1] ** 2 - walk**2 * travelled[-1] / 1.5, 0.0))
    assert sys_end == pytest.approx(2 * sys_half, rel=1e-3, abs=1e-6)
    # The systematic error itself: within the stated sigma but for the small-angle terms.
    b = math.radians(bias_deg)
    systematic = 600.0 * abs(complex((1 + scale) * math.cos(b) - 1, (1 + scale) * math.sin(b)))
    assert systematic <= 1.05 * sys_end + 1e-6
    assert systematic >= 0.95 * sys_end - 1e-6


def test_the_random_walks_spread_is_what_it_states():
    """Over many vehicles the error of each axis spreads as the stated sigma of the walk."""
    walk, seconds = 0.05, 100.0
    errors = []
    for seed in range(200):
        truth, est, sigmas, _ = run_straight(Navigation(random_walk=walk), 1.5 * seconds, 0.3,
                                             seed=seed)
        errors.append((est.state.north_m - truth.north_m, est.state.east_m - truth.east_m))
    spread = np.std(np.array(errors), axis=0)
    assert sigmas[-1] == pytest.approx(walk * math.sqrt(seconds), rel=0.01)
    # 200 samples: the std of a std is about 5 %.
    assert spread == pytest.approx([sigmas[-1]] * 2, rel=0.2)


def test_perfect_navigation_is_the_truth_itself():
    truth, est, sigmas, _ = run_straight(Navigation(), 300.0, 1.1)
    assert est.state == truth and sigmas.max() == 0.0


@settings(max_examples=30, deadline=None)
@given(current=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
       amplitude=st.floats(0.0, 0.4), period=st.floats(200.0, 2000.0),
       tide_heading=st.floats(0.0, 360.0))
def test_a_vehicle_at_rest_drifts_with_the_current_and_the_tide(current, amplitude, period,
                                                                tide_heading):
    ocean = Ocean(current=current, tide=Tide(amplitude=amplitude, period=period,
                                             heading=tide_heading))
    v = Vehicle(VehicleSpec(), VehicleState(0.0, 0.0, 10.0, 0.0), ocean)
    seconds = 500.0
    steps = round(seconds / DT_S)
    for k in range(steps):
        v.step(Command(0.0, 10.0, 0.0), DT_S, k * DT_S)
    # The integral of steady + A sin(2 pi t / T) along the tide's heading.
    w = 2 * math.pi / period
    tide_m = amplitude * (1 - math.cos(w * seconds)) / w
    h = math.radians(tide_heading)
    expected = (current[0] * seconds + tide_m * math.cos(h),
                current[1] * seconds + tide_m * math.sin(h))
    # The step takes the current at its start: an error of at most A w dt / 2 per second.
    tol = amplitude * w * DT_S * seconds / 2 + 1e-6
    assert (v.state.north_m, v.state.east_m) == pytest.approx(expected, abs=tol)
