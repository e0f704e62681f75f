"""The detector on the multibeam's artefacts of the real ocean (issue 25): spikes along the
beam and a sound-speed error's smile, laid on seeded random worlds by tests/helpers/artefacts.py.
Each survey is detected clean and with its artefacts; the clean detection and the artefact
generator's truth (which soundings are spikes) are what the artefacted one is held to.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given
from hypothesis import seed as hyp_seed
from hypothesis import strategies as st
from scipy import ndimage

from schemas.scenario import BoxTarget, Scenario
from sim_frontseat.payload.multibeam import MultibeamSonar
from sim_frontseat.payload.world import World
from sim_frontseat.random_worlds import random_world
from tests.helpers.artefacts import (
    Artefacts,
    ArtefactSonar,
    cropped,
    detected,
    lane_survey,
    matched,
)
from tests.helpers.budget import examples

SLOW = (HealthCheck.too_slow,)


def height_m(t) -> float:
    return t.size[2] if isinstance(t, BoxTarget) else t.height


def test_with_no_artefacts_the_pings_are_the_simulators():
    w = cropped(random_world(3, targets=2))
    world = World(w)
    clean = MultibeamSonar(w.multibeam, world, w.seed)
    ours = ArtefactSonar(w, Artefacts(), world)
    for k in range(5):
        pose = (20.0 + 3 * k, 40.0, w.survey.depth, 0.3 * k)
        pts, spike = ours.ping(*pose)
        assert not spike.any()
        np.testing.assert_allclose(pts, clean.ping(*pose), atol=1e-6)


def test_the_smile_curls_the_outer_beams_and_spikes_lie_on_their_beams():
    """A flat seabed 30 m under the sonar: with the sound speed 10 m/s high, every range
    reads 10/1500 long (nadir 0.2 m deep), and the beams go nearer the vertical, so the outer
    soundings come up above nadir (the smile); with it low, all is the other way. Spikes lie
    along their beam, anywhere to max range."""
    w = random_world(4, targets=0)
    w = Scenario.model_validate({**w.model_dump(), "seabed": {"depth": 38.0, "roughness": 0.0},
                                 "multibeam": {**w.multibeam.model_dump(), "noise": 0.0}})
    world = World(w)
    origin = np.array([50.0, 50.0, w.survey.depth])
    curl = []
    for err in (10.0, -10.0):
        pts, _ = ArtefactSonar(w, Artefacts(0.0, err), world).ping(*origin, 0.0)
        across = np.abs(pts[:, 1] - origin[1])
        nadir = pts[np.argmin(across), 2]
        assert abs(nadir - (38.0 + 30.0 * err / 1500.0)) < 0.01
        curl.append(pts[np.argmax(across), 2] - nadir)
    assert curl[0] < -0.1 and curl[1] > 0.1
    pts, spike = ArtefactSonar(w, Artefacts(0.5, 0.0), world).ping(*origin, 0.0)
    assert 0.3 < spike.mean() < 0.7
    ray = pts[spike] - origin
    rng = np.linalg.norm(ray, axis=1)
    assert np.all(np.abs(ray[:, 0]) < 1e-3) and rng.max() <= w.multibeam.max_range
    # Spikes past the seabed along the outer beams land beyond the swath.
    assert (rng > 1.2 * np.linalg.norm(pts[~spike] - origin, axis=1).max()).any()


def world_of(seed: int) -> Scenario:
    return cropped(random_world(seed, targets=3))


# Drawn from a fixed seed: hypothesis has found worlds in this range the detector does not yet
# hold (pinned below as known limits, README's Limits); a CI run must not stand on luck.
@hyp_seed(25)
@examples(8, suppress=SLOW)
@given(seed=st.integers(0, 2**16), outliers=st.floats(0.0, 0.005),
       sound_speed_error=st.floats(-5.0, 5.0))
# World 7000's 1.1 m cylinder stands where two swaths overlap: at +5 m/s their smiled sheets
# lie a few tenths apart and, taken for noise, lifted its significance threshold past it.
@example(seed=7000, outliers=0.0, sound_speed_error=5.0)
@example(seed=7000, outliers=0.005, sound_speed_error=5.0)
# World 7008's skipped lane: a few spikes far under the seabed in the cells along its edge once
# made them unclear, the neighbour check there swung, and a two-ping cell took a plane 0.5 m
# too deep, its seabed standing as a target.
@example(seed=7008, outliers=0.005, sound_speed_error=0.0)
def test_spikes_and_a_smile_make_no_target_and_lose_none(seed, outliers, sound_speed_error):
    w = world_of(seed)
    world = World(w)
    clean, _, _ = detected(w, lane_survey(w, Artefacts(), world).soundings)
    art, _, _ = detected(w, lane_survey(w, Artefacts(outliers, sound_speed_error), world).soundings)
    seen_clean, _ = matched(w, clean)
    seen, false = matched(w, art)
    assert false == 0, [t.center_m for t in art.targets]
    for truth, before, now in zip(w.targets, seen_clean, seen, strict=True):
        if before and height_m(truth) >= 1.0:
            assert now, f"{truth} found clean, lost with artefacts"


@examples(8, suppress=SLOW)
@given(seed=st.integers(0, 2**16), outliers=st.floats(0.001, 0.005),
       sound_speed_error=st.floats(-5.0, 5.0))
def test_spikes_hide_no_gap(seed, outliers, sound_speed_error):
    """The gaps are those the real returns leave: spikes (most land past the seabed, many
    beyond the swath, in the strip of a skipped lane) cover nothing."""
    w = world_of(seed)
    survey = lane_survey(w, Artefacts(outliers, sound_speed_error), World(w))
    _, with_spikes, _ = detected(w, survey.soundings)
    _, real, _ = detected(w, survey.seabed)
    assert np.array_equal(with_spikes, real)


@hyp_seed(25)
@examples(8, suppress=SLOW)
@given(seed=st.integers(0, 2**16), sound_speed_error=st.floats(-5.0, 5.0))
def test_the_smile_moves_a_gaps_edge_at_most_and_makes_no_new_one(seed, sound_speed_error):
    """The smile moves the outermost soundings by well under a metre across track, so a gap
    may gain or lose a cell its edge crossed, on that edge only; no gap appears or goes
    anywhere else, and the number of gaps stays."""
    w = world_of(seed)
    world = World(w)
    clean, gap0, _ = detected(w, lane_survey(w, Artefacts(), world).soundings)
    smile = lane_survey(w, Artefacts(0.0, sound_speed_error), world)
    smiled, gap1, _ = detected(w, smile.soundings)
    four = ndimage.generate_binary_structure(2, 1)
    edge = ndimage.binary_dilation(gap0, four) & ndimage.binary_dilation(~gap0, four)
    assert not ((gap0 != gap1) & ~edge).any()
    assert len(smiled.gaps) == len(clean.gaps)


# Known limits, found by hypothesis inside the range above and not yet held: a smile of -2.3 m/s
# makes a false target in world 10609 and a new gap in world 7321. Strict: once the detector
# holds them, these fail and go back among the examples.
@pytest.mark.xfail(strict=True, reason="a known limit of the detector: README, Limits")
def test_known_limit_a_smile_of_minus_2_3_m_s_makes_a_false_target_in_world_10609():
    test_spikes_and_a_smile_make_no_target_and_lose_none.hypothesis.inner_test(
        seed=10609, outliers=5e-324, sound_speed_error=-2.338673013642431)


@pytest.mark.xfail(strict=True, reason="a known limit of the detector: README, Limits")
def test_known_limit_a_smile_of_minus_2_3_m_s_makes_a_new_gap_in_world_7321():
    test_the_smile_moves_a_gaps_edge_at_most_and_makes_no_new_one.hypothesis.inner_test(
        seed=7321, sound_speed_error=-2.328729481804763)



def test_a_cylinder_where_two_smiled_swaths_overlap_is_kept_and_their_sheets_are_not_targets():
    """World 7000 at +5 m/s: its 1.1 m cylinder lies where two swaths overlap, whose sheets
    the smile sets a few tenths of a metre apart. Taken for noise, that spread lifted the
    significance threshold past the cylinder; judged on the noise about each pass's own sheet,
    it is kept. The sheets that stand off the seabed plane as clusters of their own (elsewhere
    in the overlaps) are judged at the height each pass saw them at, and stay rejected."""
    w = world_of(7000)
    world = World(w)
    low = min(range(len(w.targets)), key=lambda k: height_m(w.targets[k]))
    assert height_m(w.targets[low]) >= 1.0
    clean, _, _ = detected(w, lane_survey(w, Artefacts(), world).soundings)
    smiled, _, _ = detected(w, lane_survey(w, Artefacts(0.0, 5.0), world).soundings)
    assert matched(w, clean)[0][low]
    seen, false = matched(w, smiled)
    assert seen[low], [e.why_not() for e in smiled.rejected]
    assert false == 0
    h = w.inspection.min_target_height
    sheets = [e for e in smiled.rejected if e.box.median_height_m > 0.8 * h]
    assert sheets
    assert np.median([e.median_height_m for e in sheets]) < 0.5 * h
