"""What the real ocean does to the multibeam: soundings placed from the navigation's estimate,
spikes along the beam, and the smile of a wrong sound speed; and nothing of it when there is
none. No bus."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.frontseat import Mode
from schemas.scenario import Scenario
from sim_frontseat.payload.multibeam import MultibeamSonar
from sim_frontseat.payload.world import World
from sim_frontseat.simulation import Simulation
from tests.helpers.budget import examples

SEABED_M = 40.0
TRUE_SOUND_SPEED_MPS = 1500.0  # design 4.2: the nominal sound speed, the water's true one


def scenario(**overrides) -> Scenario:
    base = {"seabed": {"depth": SEABED_M, "roughness": 0.0}, "multibeam": {"noise": 0.0}}
    for k, v in overrides.items():
        base[k] = {**base.get(k, {}), **v} if isinstance(v, dict) else v
    return Scenario.model_validate(base)


def sonar(sc: Scenario, seed: int = 1) -> MultibeamSonar:
    return MultibeamSonar(sc.multibeam, World(sc), seed=seed)


@settings(max_examples=30, deadline=None)
@given(error=st.floats(-30.0, 30.0).filter(lambda e: abs(e) > 0.01),
       altitude=st.floats(5.0, 35.0), swath=st.floats(30.0, 150.0),
       heading=st.floats(0.0, 2 * math.pi))
def test_a_wrong_sound_speed_curls_the_swath_as_the_flat_seabed_closed_form(error, altitude,
                                                                         swath, heading):
    sc = scenario(multibeam={"swath": swath, "sound_speed_error": error, "max_range": 1000.0})
    depth = SEABED_M - altitude
    pts = sonar(sc).ping(0.0, 0.0, depth, heading)
    believed = TRUE_SOUND_SPEED_MPS + error
    nominal = np.linspace(-math.radians(swath) / 2, math.radians(swath) / 2,
                          sc.multibeam.beams)
    true = np.arcsin(TRUE_SOUND_SPEED_MPS / believed * np.sin(nominal))
    placed_depth = believed / TRUE_SOUND_SPEED_MPS * altitude * np.cos(nominal) / np.cos(true)
    across = believed / TRUE_SOUND_SPEED_MPS * altitude / np.cos(true) * np.sin(nominal)
    assert len(pts) == sc.multibeam.beams
    got_across = -pts[:, 0] * math.sin(heading) + pts[:, 1] * math.cos(heading)
    got_along = pts[:, 0] * math.cos(heading) + pts[:, 1] * math.sin(heading)
    assert np.allclose(pts[:, 2] - depth, placed_depth, atol=1e-3)
    assert np.allclose(got_across, across, atol=1e-3)
    assert np.allclose(got_along, 0.0, atol=1e-6)
    # The flat seabed no longer looks flat: it bends, upwards at the edges (a smile) when the
    # sonar believes the water faster than it is, downwards when slower.
    bend = pts[[0, -1], 2].mean() - pts[len(pts) // 2, 2]
    assert (bend < 0) == (error > 0)


def test_the_smile_at_the_swath_edge_for_3_mps_at_35_m():
    """The paper's sonar (120 degrees) 35 m above a flat seabed, the sound speed 3 m/s high:
    the edge comes out a good decimetre shallower than the nadir, against none without."""
    depth = SEABED_M - 35.0
    flat = sonar(scenario(multibeam={"swath": 120.0})).ping(0.0, 0.0, depth, 0.0)
    smile = sonar(scenario(multibeam={"swath": 120.0, "sound_speed_error": 3.0})).ping(
        0.0, 0.0, depth, 0.0)
    assert np.ptp(flat[:, 2]) < 1e-3
    edge_up = smile[len(smile) // 2, 2] - smile[[0, -1], 2].mean()
    assert 0.1 < edge_up < 0.5


@examples(20)
@given(fraction=st.floats(0.01, 0.5), altitude=st.floats(10.0, 40.0), seed=st.integers(0, 99))
def test_the_outliers_come_out_as_the_fraction_asked_anywhere_along_their_beam(fraction,
                                                                              altitude, seed):
    sc = scenario(multibeam={"outliers": fraction, "max_range": 150.0})
    mb = sonar(sc, seed)
    depth = SEABED_M - altitude
    pts = np.vstack([mb.ping(0.0, 0.0, depth, 0.0) for _ in range(40)])
    rel = pts - [0.0, 0.0, depth]
    r = np.linalg.norm(rel, axis=1)
    # On a flat seabed a true return lies on it; a spike anywhere else on its beam.
    off = np.abs(pts[:, 2] - SEABED_M) > 1e-3
    n = len(pts)
    assert abs(off.mean() - fraction) < 4 * math.sqrt(fraction * (1 - fraction) / n) + 1 / n
    assert r.max() <= 150.0 + 1e-9
    # Each spike lies along one of the fan's beams: its angle across is a beam's.
    angles = np.arctan2(rel[off, 1], rel[off, 2])
    nearest = np.abs(angles[:, None] - mb.beam_angles_rad[None, :]).min(axis=1)
    assert nearest.max() < 1e-6
    # And they are spread evenly along the whole beam, not heaped at the seabed: their mean
    # range is max_range / 2 within four standard errors of a uniform's.
    k = int(off.sum())
    if k > 30:
        assert abs(r[off].mean() / 150.0 - 0.5) < 4 * math.sqrt(1 / 12 / k)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 1000), noise=st.floats(0.01, 0.5), heading=st.floats(0, 6.28))
def test_outliers_leave_the_other_soundings_exactly_as_without(seed, noise, heading):
    """The spikes come from a stream of their own: every other return is bit for bit the one a
    sonar without spikes gives (so scenarios without them ping as they always have)."""
    plain = sonar(scenario(multibeam={"noise": noise}), seed)
    spiky = sonar(scenario(multibeam={"noise": noise, "outliers": 0.2}), seed)
    for _ in range(5):
        a = plain.ping(1.0, 2.0, 10.0, heading)
        b = spiky.ping(1.0, 2.0, 10.0, heading)
        assert a.shape == b.shape
        same = np.all(a == b, axis=1)
        assert 0.5 < same.mean() < 1.0  # the spikes moved, everything else is identical


def survey_scenario(**navigation) -> Scenario:
    return scenario(
        start=[-30.0, 0.0], survey={"area": [[0, 0], [0, 40], [400, 40], [400, 0]],
                                    "depth": 10.0, "lane_spacing": 60.0},
        navigation=navigation, targets=[{"kind": "box", "center": [150.0, 0.0],
                                         "size": [10.0, 6.0, 3.0], "yaw": 0.0}])


def test_soundings_are_placed_from_the_estimate_and_cast_from_the_truth():
    sc = survey_scenario(velocity_scale_error=0.02, heading_bias=3.0, random_walk=0.05)
    sim = Simulation(sc)
    truth_sonar = sonar(sc)  # the same world and beams, no noise: the true soundings
    pings = 0
    while sim.mode in (Mode.DIVE, Mode.SURVEY) and pings < 200:
        step = sim.step()
        if step.ping is None:
            continue
        pings += 1
        est, truth = sim.estimate.state, sim.vehicle.state
        ping = step.ping
        # The ping says where the vehicle believed it was, and that is not where it was.
        assert (ping.north_m, ping.east_m, ping.heading_rad) == (
            est.north_m, est.east_m, est.heading_rad)
        true_pts = truth_sonar.ping(truth.north_m, truth.east_m, truth.depth_m,
                                    truth.heading_rad)
        # Each sounding: the true one's offset from the true vehicle, turned by the heading's
        # error, laid from the estimated vehicle.
        b = est.heading_rad - truth.heading_rad
        rel = true_pts[:, :2] - [truth.north_m, truth.east_m]
        turned = np.column_stack([rel[:, 0] * math.cos(b) - rel[:, 1] * math.sin(b),
                                  rel[:, 0] * math.sin(b) + rel[:, 1] * math.cos(b)])
        expected = turned + np.array([est.north_m, est.east_m])
        assert np.allclose(ping.soundings[:, :2], expected, atol=0.01)
        assert np.allclose(ping.soundings[:, 2], true_pts[:, 2], atol=0.01)
    assert pings == 200
    assert math.dist((est.north_m, est.east_m), (truth.north_m, truth.east_m)) > 1.0


def test_without_navigation_errors_the_pings_are_the_true_ones_bit_for_bit():
    sim = Simulation(survey_scenario())
    truth_sonar = MultibeamSonar(sim.scenario.multibeam, sim.world, sim.scenario.seed)
    pings = 0
    while pings < 50:
        step = sim.step()
        if step.ping is not None:
            s = sim.vehicle.state
            assert np.array_equal(step.ping.soundings, truth_sonar.ping(
                s.north_m, s.east_m, s.depth_m, s.heading_rad).astype(np.float32))
            assert step.nav.north_m == s.north_m and step.nav.heading_rad == s.heading_rad
            pings += 1


def test_the_box_is_seen_where_the_navigation_maps_it():
    """A heading bias and a scale error map the whole world consistently: the box's top shows
    where p0 + (1+s) R(b) (p - p0) puts its true centre, not where it stands."""
    scale, bias = 0.03, math.radians(4.0)
    sc = survey_scenario(velocity_scale_error=scale, heading_bias=4.0)
    sim = Simulation(sc)
    tops = []
    while sim.mode in (Mode.DIVE, Mode.SURVEY):
        step = sim.step()
        if step.ping is not None:
            s = step.ping.soundings
            tops.append(s[s[:, 2] < SEABED_M - 2.0])
    top = np.vstack(tops)
    p0 = np.array(sc.start)
    rel = np.array([150.0, 0.0]) - p0
    mapped = p0 + (1 + scale) * np.array([rel[0] * math.cos(bias) - rel[1] * math.sin(bias),
                                          rel[0] * math.sin(bias) + rel[1] * math.cos(bias)])
    centre = top[:, :2].mean(axis=0)
    assert np.linalg.norm(centre - mapped) < 1.0
    assert np.linalg.norm(centre - [150.0, 0.0]) > 10.0  # and truly somewhere else
    assert sim.estimate.sigma_m > 0
    assert step.nav.position_sigma_m == pytest.approx(sim.estimate.sigma_m)
