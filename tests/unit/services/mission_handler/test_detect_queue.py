"""The detection queries after each pass flown (detect_queue.py), on their own: one at a time,
the passes flown meanwhile merged into the next, a missing detector asked again with
back-off, and what a failure leaves the mission without."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.mission import SubareaState
from services.mission_handler.detect_queue import DetectQueue
from tests.unit.services.mission_handler.test_mission_core import Quiet


def flown(*labels: str) -> list[SubareaState]:
    return [SubareaState(label=label, kind=label.partition(":")[0], ref_id=0, lines=[])
            for label in labels]


def queue(service_wait_s: float = 60.0) -> DetectQueue:
    return DetectQueue(service_wait_s, Quiet())


def test_nothing_flown_nothing_asked():
    q = queue()
    assert not q.busy and q.ask(0.0) is None
    q.after([])
    assert not q.busy and q.ask(0.0) is None


def test_a_pass_flown_is_looked_at_once_and_the_queue_is_busy_until_the_answer():
    q = queue()
    q.after(flown("inspect:3"))
    assert q.busy
    req = q.ask(10.0)
    assert (req.t_s, req.during, req.label) == (10.0, "inspection", "inspect:3")
    assert q.busy and q.ask(11.0) is None  # nothing more wanted
    q.answered()
    assert not q.busy and q.ask(12.0) is None


def test_one_query_at_a_time_the_passes_flown_meanwhile_wait_for_the_answer():
    q = queue()
    q.after(flown("inspect:0"))
    first = q.ask(10.0)
    q.after(flown("inspect:1"))
    q.after(flown("fill:2"))
    assert q.ask(11.0) is None and q.ask(50.0) is None
    q.answered()
    req = q.ask(51.0)
    assert first.label == "inspect:0"
    assert (req.during, req.label) == ("fill", "fill:2")
    assert q.ask(52.0) is None


@settings(max_examples=30)
@given(batches=st.lists(st.lists(st.sampled_from(["inspect", "fill"]), max_size=3),
                        min_size=1, max_size=6))
def test_the_passes_flown_since_the_last_query_make_one_a_fill_among_them_making_it_a_fills(
        batches):
    q = queue()
    count = 0
    kinds, labels = [], []
    for batch in batches:
        subs = flown(*[f"{k}:{count + i}" for i, k in enumerate(batch)])
        count += len(batch)
        q.after(subs)
        kinds += batch
        labels += [s.label for s in subs]
    req = q.ask(5.0)
    if not labels:
        assert req is None and not q.busy
        return
    assert req.during == ("fill" if "fill" in kinds else "inspection")
    assert req.label == labels[-1]  # the newest
    assert q.asked == (req.during, req.label) and q.wanted == []


def test_a_failure_says_what_the_mission_missed_and_the_queue_goes_on():
    q = queue()
    q.after(flown("fill:4"))
    q.ask(10.0)
    q.after(flown("inspect:5"))  # flown while the query ran
    missed = q.failed("timeout: no reply", 20.0)
    assert missed is not None and "fill:4" in missed and "timeout: no reply" in missed
    assert len(missed) <= 300
    assert q.asked is None and q.absent is None
    req = q.ask(21.0)  # the pass flown meanwhile is still looked at
    assert (req.during, req.label) == ("inspection", "inspect:5")


def test_a_missing_detector_is_asked_again_after_the_back_off():
    q = queue(service_wait_s=30.0)
    q.after(flown("fill:1"))
    q.ask(10.0)
    assert q.failed("no_queryable: nothing serves", 10.0) is None
    assert q.busy and q.asked is None
    assert q.ask(10.2) is None  # backing off
    req = q.ask(10.5)
    assert (req.during, req.label) == ("fill", "fill:1")
    q.answered()
    assert q.absent is None


@settings(max_examples=30)
@given(wait_s=st.floats(1.0, 80.0), late=st.lists(st.floats(0.0, 2.0), min_size=40,
                                                  max_size=40))
def test_a_missing_detector_is_given_up_on_after_the_wait_with_a_text_naming_it(wait_s, late):
    q = queue(service_wait_s=wait_s)
    q.after(flown("inspect:2", "fill:3"))
    t0 = t = 100.0
    req = q.ask(t)
    for extra in late:
        missed = q.failed("no_queryable: nothing serves", t)
        if missed is not None:
            break
        retry = q.absent.retry_t_s
        assert q.ask((t + retry) / 2) is None  # never during the back-off
        t = retry + extra
        again = q.ask(t)
        assert (again.during, again.label) == (req.during, req.label)
    else:
        pytest.fail("never given up")
    assert t - t0 >= wait_s
    assert f"no detector for {t - t0:.0f} s" in missed and "fill:3" in missed
    assert not q.busy and q.absent is None


def test_after_an_answer_a_later_absence_is_timed_afresh():
    q = queue(service_wait_s=5.0)
    q.after(flown("fill:1"))
    q.ask(0.0)
    q.failed("no_queryable", 0.0)
    q.ask(4.0)
    q.answered()
    q.after(flown("fill:2"))
    q.ask(100.0)
    assert q.failed("no_queryable", 100.0) is None  # not 100 s since the first absence
    assert q.absent.since_t_s == 100.0


def test_a_pass_re_wanted_after_a_missing_detector_keeps_the_newest_label():
    """BUG (reported to the lead): when a query finds no detector, `failed` puts its pass
    back at the end of `wanted`, after any pass flown while the query was out; `ask` takes
    the last one as the newest, so the query asked again is labelled with the older pass
    (and so is what the mission missed, if it is given up). Putting the pass back first
    (`self.wanted.insert(0, ...)`) keeps the newest last."""
    q = queue()
    q.after(flown("inspect:0"))
    q.ask(10.0)
    q.after(flown("inspect:1"))  # flown while the query was out
    assert q.failed("no_queryable: nothing serves", 10.0) is None
    req = q.ask(20.0)
    assert req.label == "inspect:1"
