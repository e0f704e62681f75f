"""The survey's detection waited for after the handover (survey_detection.py), on its own: the
newest report, the bathymetry a moment behind it, and the looks at the path ahead."""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

from services.mission_handler.survey_detection import SurveyDetection, no_detection
from tests.unit.services.mission_handler.test_mission_core import flat, report


def numbered(seq: int):
    return report().model_copy(update={"seq": seq})


# -- the report ----------------------------------------------------------------------------


@settings(max_examples=30)
@given(seqs=st.lists(st.integers(0, 10), min_size=1, max_size=12),
       kept=st.none() | st.integers(0, 10))
def test_only_a_newer_report_is_heard(seqs, kept):
    s = SurveyDetection(None if kept is None else numbered(kept))
    newest = kept
    for k, seq in enumerate(seqs):
        heard = s.heard(numbered(seq), wall_s=float(k))
        assert heard == (newest is None or seq > newest)
        if heard:
            newest = seq
            assert s.report_wall_s == float(k)
        assert s.report.seq == newest


def test_a_resumed_handlers_report_is_ready_at_once():
    s = SurveyDetection(numbered(0))  # from the checkpoint: heard at no wall time
    assert s.report_wall_s is None and s.ready(0.0)


def test_no_report_is_never_ready():
    s = SurveyDetection(None)
    assert not s.ready(1e9)
    s.bathymetry = flat()
    assert not s.ready(1e9)


@settings(max_examples=30)
@given(heard_at=st.floats(0.0, 1e4), after=st.floats(0.0, 3.0), bathymetry=st.booleans())
def test_ready_waits_up_to_a_wall_second_for_the_bathymetry(heard_at, after, bathymetry):
    s = SurveyDetection(None)
    if bathymetry:
        s.bathymetry = flat()
    s.heard(numbered(0), heard_at)
    now = heard_at + after
    assert s.ready(now) == (bathymetry or now - heard_at >= 1.0)


def test_the_bathymetry_coming_ends_the_wait_at_once():
    s = SurveyDetection(None)
    s.heard(numbered(0), 5.0)
    assert not s.ready(5.2)
    s.bathymetry = flat()
    assert s.ready(5.2)


# -- looking at the path ahead -------------------------------------------------------------


def test_no_look_before_the_wait_starts():
    s = SurveyDetection(None)
    assert not s.look_due(0.0) and not s.look_due(1e9)


@settings(max_examples=30)
@given(start=st.floats(0.0, 1e4), gaps=st.lists(st.floats(0.0, 1.2), min_size=1,
                                                 max_size=30))
def test_a_look_is_due_every_half_wall_second(start, gaps):
    """Looked for at any times: a look is due once half a wall second has passed since the
    last (the start counts as one), and not before."""
    s = SurveyDetection(None)
    s.waiting_from(start)
    last = start
    for t in itertools.accumulate(gaps, initial=start):
        due = s.look_due(t)
        assert due == (t - last >= 0.5)
        if due:
            last = t


# -- a resumed handler's bathymetry --------------------------------------------------------


@settings(max_examples=30)
@given(start=st.floats(0.0, 1e4), after=st.floats(0.0, 3.0))
def test_bathymetry_is_due_only_for_a_resumed_handler_within_a_wall_second(start, after):
    fresh, resumed = SurveyDetection(None), SurveyDetection(numbered(0))
    fresh.waiting_from(start)
    resumed.waiting_from(start, resumed=True)
    assert not fresh.bathymetry_due(start + after)
    assert resumed.bathymetry_due(start + after) == (start + after < start + 1.0)
    resumed.bathymetry = flat()
    assert not resumed.bathymetry_due(start + after)


def test_no_bathymetry_is_due_before_the_wait_starts():
    assert not SurveyDetection(numbered(0)).bathymetry_due(0.0)


def test_no_detection_says_how_long_and_the_limit():
    text = no_detection(91.4, 90.0)
    assert "no detection within 91 s of the handover (the limit: 90 s)" in text
    assert "nothing was inspected or filled" in text
