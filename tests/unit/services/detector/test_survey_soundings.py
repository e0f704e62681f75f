"""Which pings the detector keeps of the survey, and what it hands to detection."""

from __future__ import annotations

import numpy as np

from schemas.multibeam import MultibeamPing
from services.detector.soundings import SurveySoundings, plausible


def ping(seq: int, soundings, beams: int = 256) -> MultibeamPing:
    return MultibeamPing(t_s=float(seq), seq=seq, north_m=0.0, east_m=0.0, depth_m=5.0,
                         heading_rad=0.0, beams=beams,
                         soundings=np.asarray(soundings, dtype=np.float32).reshape(-1, 3))


def below(n: int, depth: float = 30.0) -> np.ndarray:
    return np.column_stack([np.zeros(n), np.linspace(-20, 20, n), np.full(n, depth)])


def test_plausible_pings_pass_and_impossible_ones_say_why():
    assert plausible(ping(0, below(10)), 150.0) is None
    assert plausible(ping(0, np.zeros((0, 3))), 150.0) is None
    assert "soundings from 4 beams" in plausible(ping(0, below(5), beams=4), 150.0)
    assert "beyond the sonar's 150 m" in plausible(ping(0, [[5000.0, 0.0, 30.0]]), 150.0)


def test_kept_pings_are_concatenated_at_the_cut_and_later_ones_ignored():
    survey = SurveySoundings(150.0, 1000)
    assert survey.add(ping(0, below(3))).kept
    assert survey.add(ping(1, below(4))).kept
    assert (survey.count, survey.pings, survey.refused) == (7, 2, 0)
    soundings = survey.cut()
    assert soundings.shape == (7, 3) and soundings.dtype == np.float32
    after = survey.add(ping(2, below(5)))
    assert not after.kept and after.implausible is None  # the backseat's own passes
    assert (survey.count, survey.refused) == (7, 0)


def test_an_implausible_ping_is_refused_with_its_reason():
    survey = SurveySoundings(150.0, 1000)
    taken = survey.add(ping(0, [[5000.0, 0.0, 30.0]]))
    assert not taken.kept and "beyond" in taken.implausible
    assert survey.refused == 1 and survey.count == 0


def test_beyond_the_limit_pings_are_refused_quietly():
    survey = SurveySoundings(150.0, max_soundings=10)
    assert survey.add(ping(0, below(8))).kept
    full = survey.add(ping(1, below(3)))
    assert not full.kept and full.implausible is None
    assert survey.add(ping(2, below(2))).kept  # what still fits is kept
    assert (survey.count, survey.refused) == (10, 1)


def test_a_survey_without_pings_gives_no_soundings():
    assert SurveySoundings(150.0, 10).cut().shape == (0, 3)
