"""The subareas and where each stands (tour.py), on their own: made from the survey's
detection, marked done, planned again after a take-back, added to by a later detection,
skipped, summed up."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.detection import DetectedTarget, DetectionReport
from schemas.mission import MissionCheckpoint, Phase, SubareaState
from services.mission_handler.subareas import inspection
from services.mission_handler.tour import Tour
from tests.unit.services.mission_handler.test_mission_core import SPEC, Quiet, report

STATUSES = ("pending", "planned", "done", "skipped")


def tour(subs: list[SubareaState] | None = None) -> Tour:
    t = Tour(MissionCheckpoint(), SPEC, Quiet())
    t.state.subareas = subs or []
    return t


def target(i: int, n: float = 0.0, length: float = 14.0) -> DetectedTarget:
    return DetectedTarget(id=i, center_m=(100.0 + 60 * i + n, 180.0), size_m=(length, 8.0, 3.0),
                          yaw_rad=0.5, top_depth_m=41.0, points=300)


def seen(targets: list[DetectedTarget], seq: int = 1, merged=None) -> DetectionReport:
    return DetectionReport(t_s=950.0, seq=seq, during="inspection", soundings=10, cell_m=5.0,
                           targets=targets, merged=merged or {}, detect_s=0.1)


def insp(i: int, status: str = "pending", path_ids=None) -> SubareaState:
    s = inspection(target(i), SPEC)
    return SubareaState(label=s.label, kind="inspect", ref_id=i, lines=list(s.lines),
                        status=status, path_ids=path_ids or [])


def fill(i: int, status: str = "pending", path_ids=None) -> SubareaState:
    return SubareaState(label=f"fill:{i}", kind="fill", ref_id=i,
                        lines=[((0.0, 0.0, 10.0), (50.0, 0.0, 10.0))], status=status,
                        path_ids=path_ids or [])


# -- made ----------------------------------------------------------------------------------


def test_made_from_the_survey_targets_first_then_gaps_all_pending():
    t = tour()
    r = report(targets=3, gaps=2)
    t.make(r, None, (0.0, 0.0, 10.0), climb_slope=0.2)
    kinds = [s.kind for s in t.subareas]
    assert kinds == ["inspect"] * 3 + ["fill"] * 2
    assert sorted(s.ref_id for s in t.subareas if s.kind == "inspect") == [0, 1, 2]
    assert all(s.status == "pending" and s.path_ids == [] for s in t.subareas)
    assert t.state.detection is r
    assert t.pending() is t.subareas[0] and not t.all_planned() and not t.any_planned()


def test_made_without_a_start_it_starts_at_the_first_subarea():
    t = tour()
    t.make(report(targets=2, gaps=0), None, None, climb_slope=0.2)
    assert len(t.subareas) == 2


def test_nothing_found_makes_nothing_and_all_is_planned():
    t = tour()
    t.make(report(targets=0, gaps=0), None, None, climb_slope=0.2)
    assert t.subareas == [] and t.pending() is None and t.all_planned()


# -- marked done, planned again -----------------------------------------------------------


SUBS = st.lists(st.tuples(st.sampled_from(STATUSES), st.integers(0, 3)), min_size=1,
                max_size=8)


def built(spec) -> list[SubareaState]:
    """Subareas with the given statuses, each with that many paths."""
    subs = []
    for k, (status, n) in enumerate(spec):
        subs.append(insp(k, status, [f"inspect:{k}/line/{j}" for j in range(n)]))
    return subs


@settings(max_examples=30)
@given(spec=SUBS, done_bits=st.lists(st.booleans(), min_size=40, max_size=40))
def test_mark_done_takes_only_planned_subareas_whose_last_path_is_flown(spec, done_bits):
    subs = built(spec)
    every = [p for s in subs for p in s.path_ids]
    done = {p for p, bit in zip(every, done_bits, strict=False) if bit}
    before = [s.status for s in subs]
    t = tour(subs)
    finished = t.mark_done(done)
    for s, was in zip(subs, before, strict=True):
        flown = bool(s.path_ids) and s.path_ids[-1] in done
        assert (s in finished) == (was == "planned" and flown)
        assert s.status == ("done" if s in finished else was)
    assert t.mark_done(done) == []  # once


@settings(max_examples=30)
@given(spec=SUBS, done_bits=st.lists(st.booleans(), min_size=40, max_size=40))
def test_after_a_take_back_the_unflown_planned_are_pending_and_the_rest_stay(spec, done_bits):
    subs = built(spec)
    every = [p for s in subs for p in s.path_ids]
    done = {p for p, bit in zip(every, done_bits, strict=False) if bit}
    before = [s.status for s in subs]
    tour(subs).replan_unflown(done)
    for s, was in zip(subs, before, strict=True):
        flown = bool(s.path_ids) and s.path_ids[-1] in done
        assert s.status == ("pending" if was == "planned" and not flown else was)


def test_planned_keeps_its_paths():
    s = insp(0)
    t = tour([s])
    t.planned(s, ["inspect:0/transit/1", "inspect:0/line/2"])
    assert s.status == "planned" and s.path_ids[-1] == "inspect:0/line/2"
    assert t.any_planned() and t.all_planned() and t.pending() is None


def test_skip_keeps_the_reason_and_the_summary_lists_the_skipped_and_the_unfinished():
    a, b, c = insp(0, "done"), insp(1), fill(0, "done")
    t = tour([a, b, c])
    t.skip(b, "planner: no_path: boxed in", lines_sent=0)
    assert b.status == "skipped" and b.reason == "planner: no_path: boxed in"
    t.state.unfinished.append("the detection after fill:0 failed (timeout)")
    text = t.summary()
    assert text.startswith("2 of 3 subareas done")
    assert "skipped: inspect:1 (planner: no_path: boxed in)" in text
    assert text.endswith("; the detection after fill:0 failed (timeout)")
    assert tour([insp(0, "done")]).summary() == "1 of 1 subareas done"


# -- a later detection ---------------------------------------------------------------------


def test_a_new_target_is_inspected_before_the_first_pending_subarea():
    subs = [insp(0, "done"), insp(1, "planned"), fill(0), fill(1)]
    t = tour(subs)
    r = seen([target(0), target(1), target(7)])
    t.update(r, begun=None)
    assert t.state.detection is r
    assert [s.label for s in t.subareas] == ["inspect:0", "inspect:1", "inspect:7", "fill:0",
                                             "fill:1"]
    new = t.subareas[2]
    assert new.status == "pending" and new.lines == list(inspection(target(7), SPEC).lines)


def test_with_nothing_pending_a_new_target_comes_last():
    t = tour([insp(0, "done"), fill(0, "skipped")])
    t.update(seen([target(0), target(3), target(4)]), begun=None)
    assert [s.label for s in t.subareas] == ["inspect:0", "fill:0", "inspect:3", "inspect:4"]


def test_a_target_already_covered_is_never_inspected_twice():
    t = tour([insp(0, "done"), insp(1, "planned"), insp(2, "skipped"), insp(3), fill(0)])
    r = seen([target(0), target(1), target(2), target(3)])
    t.update(r, begun=None)
    t.update(r, begun=None)
    assert [s.label for s in t.subareas] == ["inspect:0", "inspect:1", "inspect:2",
                                             "inspect:3", "fill:0"]


@settings(max_examples=30)
@given(reports=st.lists(st.sets(st.integers(0, 8), max_size=6), min_size=1, max_size=6),
       moves=st.lists(st.sampled_from(STATUSES), min_size=60, max_size=60))
def test_over_any_reports_each_target_seen_has_one_inspection(reports, moves):
    t = tour([fill(0), fill(1)])
    steps = iter(moves)
    ever: set[int] = set()
    for ids in reports:
        before = [s.label for s in t.subareas]
        at = next((k for k, s in enumerate(t.subareas) if s.status == "pending"), len(before))
        t.update(seen([target(i) for i in sorted(ids)]), begun=None)
        fresh = sorted(ids - ever)
        ever |= ids
        inspected = [s.ref_id for s in t.subareas if s.kind == "inspect"]
        assert sorted(inspected) == sorted(ever)
        # the new ones, in the report's order, just before the first pending subarea
        assert [s.label for s in t.subareas] == [
            *before[:at], *(f"inspect:{i}" for i in fresh), *before[at:]]
        # meanwhile the mission goes on: subareas move on
        for s in t.subareas:
            s.status = next(steps, s.status)
    assert sum(s.kind == "fill" for s in t.subareas) == 2


def test_pieces_merged_give_way_to_one_pass_unless_one_has_begun():
    # 0 is being planned; 1 was a piece of 0; 3 was a piece of 2, neither begun
    subs = [insp(0), insp(1), insp(2), insp(3), fill(0)]
    t = tour(subs)
    begun = subs[0]
    whole = target(2, length=30.0)
    r = seen([target(0), whole], merged={1: 0, 3: 2})
    t.update(r, begun=begun)
    inspections = [s for s in t.subareas if s.kind == "inspect"]
    assert sorted(s.ref_id for s in inspections) == [0, 2]
    assert any(s is begun for s in t.subareas)  # the pass under way stays, for the whole
    (two,) = [s for s in inspections if s.ref_id == 2]
    a, b = two.lines[0]
    piece = inspection(target(2), SPEC).lines[0]
    # made from the whole target's box (16 m longer), not the piece's
    assert math.dist(a[:2], b[:2]) == pytest.approx(math.dist(piece[0][:2], piece[1][:2]) + 16.0)
    assert t.subareas[-1].label == "fill:0"


def moved(t: DetectedTarget, along_m: float = 0.0, across_m: float = 0.0,
          **update) -> DetectedTarget:
    """The target with its centre moved along its axis and across it."""
    u = (math.cos(t.yaw_rad), math.sin(t.yaw_rad))
    n, e = t.center_m
    return t.model_copy(update={"center_m": (n + along_m * u[0] - across_m * u[1],
                                             e + along_m * u[1] + across_m * u[0]), **update})


def piece_flown(whole: DetectedTarget, along_m: float, across_m: float,
                shift_m=(0.0, 0.0)) -> SubareaState:
    """Target 1's pass, flown: made from a 10 m piece so far along and across the whole, in a
    frame `shift_m` from the survey's."""
    piece = moved(whole, along_m, across_m, id=1, size_m=(10.0, 4.0, 3.0))
    piece = piece.model_copy(update={"center_m": (piece.center_m[0] + shift_m[0],
                                                  piece.center_m[1] + shift_m[1])})
    s = inspection(piece, SPEC).as_state()
    return s.model_copy(update={"status": "done", "path_ids": ["inspect:1/line/3"],
                                "shift_m": shift_m})


@given(along=st.floats(-15.0, 15.0), across=st.floats(-0.5, 0.5))
def test_a_piece_flown_over_the_whole_targets_centre_counts_for_it(along, across):
    whole = target(0, length=40.0)
    t = tour([piece_flown(whole, along, across), insp(0), fill(0)])
    again = t.update(seen([whole], merged={1: 0}), begun=None)
    assert [s.label for s in t.subareas] == ["inspect:1", "fill:0"] and again == []
    assert t.state.unfinished == []


@given(along=st.floats(-15.0, 15.0), across=st.floats(2.0, 8.0), side=st.sampled_from([-1, 1]))
def test_a_piece_flown_beside_the_whole_targets_centre_gets_it_a_pass_of_its_own(
        along, across, side):
    whole = target(0, length=40.0)
    t = tour([piece_flown(whole, along, side * across), insp(0), fill(0)])
    r = seen([whole], merged={1: 0})
    again = t.update(r, begun=None)
    assert [s.label for s in t.subareas] == ["inspect:1", "inspect:0.2", "fill:0"]
    assert again == [t.subareas[1]]
    assert t.subareas[1].lines == list(inspection(whole, SPEC).lines)  # the whole's box
    assert t.update(r, begun=None) == []  # one is to come: not another
    assert len(t.subareas) == 3


def test_a_pass_is_judged_in_the_frame_it_was_made_in():
    whole = target(0, length=40.0)
    shift = (3.0, -4.0)
    over = piece_flown(whole, 5.0, 0.0, shift_m=shift)  # over it, in a frame 5 m off
    t = tour([over, fill(0)])
    assert t.update(seen([whole], merged={1: 0}), begun=None) == []
    blind = over.model_copy(update={"shift_m": (0.0, 0.0)})  # the same line, taken as unshifted
    t = tour([blind, fill(0)])
    assert [s.label for s in t.update(seen([whole], merged={1: 0}), begun=None)] == \
        ["inspect:0.2"]


def test_with_the_relocation_off_only_a_whole_of_pieces_is_passed_again():
    first = target(0)
    t = tour([insp(0, "done", ["inspect:0/line/2"]), fill(0)])
    t.follow_moves = False
    assert t.update(seen([moved(first, across_m=4.0)]), begun=None) == []  # moved: left
    whole = moved(target(0, length=40.0), across_m=4.0)
    assert [s.label for s in t.update(seen([whole], merged={1: 0}), begun=None)] == \
        ["inspect:0.2"]


def test_a_target_whose_box_moves_off_its_flown_pass_is_passed_once_more_then_told():
    first = target(0)
    t = tour([insp(0, "done", ["inspect:0/line/2"]), fill(0)])
    assert t.update(seen([first]), begun=None) == []  # as it was: inspected
    again = t.update(seen([moved(first, across_m=4.0)]), begun=None)
    assert [s.label for s in again] == ["inspect:0.2"]
    again[0].status = "done"
    assert t.update(seen([moved(first, across_m=4.0)]), begun=None) == []  # the second is over it
    # seen elsewhere again: two passes are all a target gets, and the outcome says so
    assert t.update(seen([moved(first, across_m=-4.0)]), begun=None) == []
    assert [s.label for s in t.subareas] == ["inspect:0", "inspect:0.2", "fill:0"]
    (said,) = t.state.unfinished
    assert said.startswith("target 0:") and "m from its centre" in said
    t.update(seen([moved(first, across_m=-5.0)]), begun=None)
    assert len(t.state.unfinished) == 1


# -- what it tells -------------------------------------------------------------------------


def test_the_subarea_a_path_belongs_to():
    t = tour([insp(0), fill(2)])
    assert t.flying("fill:2/line/9").label == "fill:2"
    assert t.flying("inspect:0/r1.transit/3").label == "inspect:0"
    assert t.flying("hold/line/4") is None and t.flying(None) is None


def test_the_status_counts_and_names_what_is_flown_and_planned():
    t = tour([insp(0, "done"), insp(1, "skipped"), fill(0, "planned"), fill(1)])
    t.state.unfinished.append("something missed")
    st_ = t.status(12.0, Phase.FILLING, "fill:0/line/5", "fill:1", "x" * 900)
    assert (st_.subareas_total, st_.subareas_done, st_.subareas_skipped) == (4, 1, 1)
    assert st_.current == "fill:0" and st_.planning == "fill:1" and st_.phase is Phase.FILLING
    assert len(st_.detail) == 500 and st_.unfinished == ["something missed"]
    assert t.status(13.0, Phase.PLANNING, "hold/line/1", None, "").current is None
