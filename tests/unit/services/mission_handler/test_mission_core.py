"""The mission handler's decisions, one at a time, with no bus and no clock: the core is fed
messages and moments, and what it returns is checked against the mission's rules."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.bathymetry import BathymetryModel
from schemas.detection import CoverageGap, DetectedTarget, DetectionReport
from schemas.frontseat import FrontseatEvent, FrontseatStatus, Mode
from schemas.mission import MissionCheckpoint, MissionSpec, Phase
from schemas.nav import NavState
from schemas.planning import PathProgress, PlanReply, Route
from services.mission_handler.actions import (
    AskDetector,
    AskPlanner,
    Now,
    SaveCheckpoint,
    SendCommand,
    SendPath,
)
from services.mission_handler.core import MissionCore
from services.mission_handler.params import HandlerParams
from services.mission_handler.stage import Stage
from services.mission_handler.subareas import inspection

SPEC = MissionSpec()  # the paper's: 1.5 m/s, survey at 10 m


class Quiet:
    def __getattr__(self, _name):
        return lambda *a, **k: None


def nav(n=0.0, e=0.0, depth=10.0, heading=0.0, t=900.0) -> NavState:
    return NavState(t_s=t, north_m=n, east_m=e, depth_m=depth, altitude_m=30.0,
                    heading_rad=heading, surge_mps=1.5, depth_rate_mps=0.0)


def now(t=900.0, compute_speed=50.0, wall=0.0, mode: Mode | None = Mode.BACKSEAT, **nav_kw) -> Now:
    status = None if mode is None else FrontseatStatus(
        t_s=t, mode=mode, mode_since_s=0.0, mission_timeout_s=7200.0)
    return Now(t_s=t, compute_speed=compute_speed, nav=nav(t=t, **nav_kw), frontseat=status,
               wall_s=wall)


def event(kind: str, t=900.0, mode=Mode.HANDOVER) -> FrontseatEvent:
    return FrontseatEvent(t_s=t, kind=kind, mode=mode, deadline_s=t + 10.0)


def flat(depth=45.0) -> BathymetryModel:
    planes = np.zeros((40, 40, 3))
    planes[..., 0] = depth
    return BathymetryModel(t_s=0, origin_m=(-400.0, -400.0), cell_m=20.0, planes=planes)


def report(targets=1, gaps=1) -> DetectionReport:
    ts = [DetectedTarget(id=i, center_m=(120.0 + 60 * i, 180.0), size_m=(14.0, 12.0, 3.0),
                         yaw_rad=0.5, top_depth_m=41.0, points=500) for i in range(targets)]
    gs = [CoverageGap(id=i, polygon_m=[(0.0, 200.0 + 80 * i), (0.0, 240.0 + 80 * i),
                                       (300.0, 240.0 + 80 * i), (300.0, 200.0 + 80 * i)],
                      area_m2=12000.0, cells=480) for i in range(gaps)]
    return DetectionReport(t_s=905.0, soundings=10**6, cell_m=5.0, targets=ts, gaps=gs,
                           detect_s=0.2)


def core(state: MissionCheckpoint | None = None, **params) -> MissionCore:
    return MissionCore(HandlerParams(mission=SPEC, **params), state, Quiet())


def paths(actions) -> list:
    return [a.message for a in actions if isinstance(a, SendPath)]


def asks(actions) -> list:
    return [a.request for a in actions if isinstance(a, AskPlanner)]


def commands(actions) -> list:
    return [a.message for a in actions if isinstance(a, SendCommand)]


def answer(request, length=None) -> PlanReply:
    """What a planner would say: a straight way from start to goal, 1 m apart."""
    a = (request.start.north_m, request.start.east_m, request.start.depth_m)
    b = (request.goal.north_m, request.goal.east_m, request.goal.depth_m)
    n = max(int(math.dist(a, b)) + 1, 2)
    pts = np.linspace(a, b, n)
    route = Route(path_id=request.request_id, points=pts, speed_mps=1.5)
    return PlanReply(request_id=request.request_id, path=route, stage="rrt_star",
                     planning_s=0.01, length_m=route.length_m, note="")


def handed_over(**params) -> tuple[MissionCore, list]:
    c = core(**params)
    out = c.on_event(event("handover"), now(n=5.0, e=7.0, heading=1.0))
    return c, out


def planning(targets=1, gaps=1, **params) -> tuple[MissionCore, AskPlanner]:
    c, _ = handed_over(**params)
    c.on_bathymetry(flat(), now())
    (req,) = asks(c.on_detection(report(targets, gaps), now()))
    return c, req


def fly_all(c: MissionCore, req, t=910.0) -> list:
    """Answer every query as it comes; every path the core sends meanwhile."""
    sent = []
    while req is not None:
        out = c.on_plan_reply(answer(req), now(t=t))
        sent += paths(out)
        nxt = asks(out)
        req = nxt[0] if nxt else None
    return sent


# -- the handover --------------------------------------------------------------------------


def test_at_the_handover_it_holds_control_straight_ahead_at_survey_depth():
    c, out = handed_over(first_plan_s=3.0)
    (hold,) = paths(out)
    assert hold.mode == "replace" and hold.kind == "hold"
    pts = hold.path.points
    assert np.allclose(pts[0], (5.0, 7.0, SPEC.survey.depth))
    assert np.allclose(pts[:, 2], SPEC.survey.depth)
    d = pts[-1, :2] - pts[0, :2]
    assert math.atan2(d[1], d[0]) == pytest.approx(1.0)  # the vehicle's heading
    # as long as the first plan is expected to take, in mission time at this speed
    assert hold.path.length_m == pytest.approx(3.0 * 50.0 * SPEC.vehicle.speed, rel=0.01)
    assert any(isinstance(a, SaveCheckpoint) for a in out)
    assert c.state.handover_t_s == 900.0 and c.phase is Phase.HANDOVER


def test_without_navigation_the_hold_waits_for_the_first_fix():
    c = core()
    out = c.on_event(event("handover"), Now(t_s=900.0, compute_speed=50.0))
    assert paths(out) == []
    assert paths(c.on_tick(now())) != []


def test_a_second_handover_event_changes_nothing():
    c, _ = handed_over()
    assert paths(c.on_event(event("handover", t=950.0), now())) == []
    assert c.state.handover_t_s == 900.0


def test_control_lost_before_the_handover_is_not_its_business():
    c = core()
    c.on_event(event("setpoint_timeout", mode=Mode.LOITER), now())
    assert not c.control.lost


# -- keeping path ahead while the detector works -------------------------------------------


def test_while_waiting_for_detection_a_long_hold_is_cut_to_what_a_query_needs():
    c, _ = handed_over(first_plan_s=3.0, plan_budget_s=1.0)
    first = c.ahead.sent[-1]
    c.on_progress(PathProgress(t_s=901, path_id=first.path_id, along_m=3.0, length_m=225.0,
                               cross_track_m=0.0, queued=0, done=[]), now())
    (cut,) = paths(c.on_tick(now(wall=0.6)))
    need_m = (1.0 + 1.5) * 50.0 * SPEC.vehicle.speed
    assert cut.mode == "replace" and cut.kind == "hold"
    assert cut.path.length_m == pytest.approx(need_m + 2.0, abs=2.5)
    assert np.allclose(cut.path.points[0, :2], c.ahead.last_points[0, :2])


def test_while_waiting_for_detection_a_short_queue_is_extended():
    c, _ = handed_over(first_plan_s=0.5)  # 37.5 m: less than a query needs
    before = c.ahead.ahead_s()
    (more,) = paths(c.on_tick(now(wall=0.5)))
    assert more.mode == "append"
    assert c.ahead.ahead_s() == pytest.approx(c.plans.mission_s(50.0), rel=0.01)
    assert c.ahead.ahead_s() > before


def test_the_path_ahead_is_looked_at_every_half_wall_second_of_the_wait():
    c, _ = handed_over(first_plan_s=0.5)
    first = c.ahead.sent[-1]
    out = c.on_progress(PathProgress(t_s=901, path_id=first.path_id, along_m=1.0,
                                     length_m=37.5, cross_track_m=0.0, queued=0, done=[]),
                        now(wall=0.3))
    assert paths(out) == []  # a report that comes at once needs no more path
    assert len(paths(c.on_tick(now(wall=0.55)))) == 1
    assert paths(c.on_tick(now(wall=0.8))) == []  # not again before another half second


@settings(max_examples=60, deadline=None)
@given(speed=st.floats(1.0, 100.0), along=st.floats(0.0, 1.0), first=st.floats(0.2, 8.0))
def test_after_a_tick_the_queue_lasts_at_least_one_query(speed, along, first):
    c = core(first_plan_s=first)
    c.on_event(event("handover"), now(compute_speed=speed))
    hold = c.ahead.sent[-1]
    c.on_progress(PathProgress(t_s=901, path_id=hold.path_id, along_m=along * hold.length_m,
                               length_m=hold.length_m, cross_track_m=0.0, queued=0, done=[]),
                  now(compute_speed=speed))
    c.on_tick(now(compute_speed=speed, wall=0.5))
    need = c.plans.mission_s(speed)
    assert c.ahead.ahead_s() >= need - 2.0 / SPEC.vehicle.speed
    # and never far more than that plus the slack, unless the hold was already short
    assert c.ahead.ahead_s() <= max(need + 20.0 + 2.0, 20.0 / SPEC.vehicle.speed + need)


# -- planning the subareas -----------------------------------------------------------------


def test_the_detection_starts_planning_from_the_end_of_the_hold():
    c, req = planning()
    assert c.stage is Stage.PLANNING and c.plans.label == c.state.subareas[0].label
    tail = c.ahead.tail
    assert (req.start.north_m, req.start.east_m) == (tail.north_m, tail.east_m)
    assert req.budget_s == c.params.plan_budget_s
    first = c.state.subareas[0]
    a = first.lines[0][0]
    assert (req.goal.north_m, req.goal.east_m, req.goal.depth_m) == pytest.approx(a)
    assert [s.status for s in c.state.subareas] == ["pending"] * 2
    # targets are obstacles, inflated by the margin, down to below the seabed
    (ob,) = req.obstacles
    assert ob.size_m == pytest.approx((14.0 + 10.0, 12.0 + 10.0))
    assert ob.bottom_depth_m > 45.0


def test_detection_waits_a_moment_for_the_bathymetry():
    c, _ = handed_over()
    assert asks(c.on_detection(report(), now(wall=10.0))) == []
    assert asks(c.on_tick(now(wall=10.5))) == []
    (req,) = asks(c.on_tick(now(wall=11.1)))  # then goes on without it
    assert req.bathymetry is None


def test_each_answer_sends_the_transit_then_the_line_and_asks_for_the_next():
    c, req = planning()
    out = c.on_plan_reply(answer(req), now(t=910.0))
    transit, line = paths(out)
    assert (transit.kind, transit.mode) == ("transit", "append")
    assert line.kind == c.state.subareas[0].kind
    assert np.allclose(transit.path.points[-1], line.path.points[0], atol=1e-6)
    assert transit.planning_s == pytest.approx(0.01) and line.planning_s == 0.0
    (nxt,) = asks(out)
    assert c.state.subareas[0].status == "planned"
    assert c.state.subareas[0].path_ids == [transit.path.path_id, line.path.path_id]
    # the next query starts where the line ends
    assert (nxt.start.north_m, nxt.start.east_m) == pytest.approx(tuple(line.path.points[-1, :2]))


def test_a_failed_query_is_retried_once_with_twice_the_budget_then_skipped():
    c, req = planning()
    out = c.on_plan_failed(req.request_id, "no_path", "boxed in", now())
    (again,) = asks(out)
    assert again.budget_s == 2 * req.budget_s and again.goal == req.goal
    out = c.on_plan_failed(again.request_id, "timeout", "slow", now())
    first = c.state.subareas[0]
    assert first.status == "skipped" and "timeout" in first.reason
    (nxt,) = asks(out)  # on with the next subarea
    assert nxt.goal != req.goal


@pytest.mark.parametrize("reason", ["invalid_request", "goal_invalid"])
def test_a_query_that_cannot_succeed_is_not_retried(reason):
    c, req = planning()
    c.on_plan_failed(req.request_id, reason, "no", now())
    assert c.state.subareas[0].status == "skipped"


def test_an_answer_to_a_question_no_longer_asked_is_ignored():
    c, req = planning()
    stale = answer(req).model_copy(update={"request_id": "inspect:0/q0.1/999"})
    assert paths(c.on_plan_reply(stale, now())) == []
    assert c.plans.job is not None and c.plans.job.asked == req.request_id


def flown(c: MissionCore, sent, t=1500.0) -> list:
    done = [p.path.path_id for p in sent]
    return c.on_progress(PathProgress(t_s=t, path_id=None, along_m=0, length_m=0,
                                      cross_track_m=0, queued=0, done=done), now(t=t))


def detect_asks(actions) -> list:
    return [a.request for a in actions if isinstance(a, AskDetector)]


def test_when_every_subarea_is_flown_and_detected_again_it_says_mission_done():
    c, req = planning()
    sent = fly_all(c, req)
    assert all(s.status == "planned" for s in c.state.subareas)
    assert commands(c.on_tick(now())) == []  # planned is not flown
    out = flown(c, sent)
    assert commands(out) == []  # the passes may have shown something: the detector first
    (ask,) = detect_asks(out)
    assert ask.during == "fill"  # a fill and an inspection flown: the fill's word counts
    assert c.awaiting_computation()
    again = report().model_copy(update={"seq": 1, "t_s": 1501.0, "during": "fill"})
    (cmd,) = commands(c.on_detect_answered(again, "", now(t=1501.0)))
    assert cmd.kind == "mission_done" and "2 of 2 subareas done" in cmd.reason
    assert c.state.mission_done and c.phase is Phase.DONE
    assert all(s.status == "done" for s in c.state.subareas)


def test_a_target_found_during_the_fill_is_inspected_once_before_mission_done():
    c, req = planning()
    sent = fly_all(c, req)
    flown(c, sent)
    found = DetectedTarget(id=7, center_m=(150.0, 220.0), size_m=(20.0, 8.0, 5.0),
                           yaw_rad=1.0, top_depth_m=38.0, points=900, found_t_s=1501.0,
                           found_in="fill")
    first = report()
    again = first.model_copy(update={"seq": 1, "t_s": 1501.0, "during": "fill", "new_ids": [7],
                                     "targets": [*first.targets, found]})
    out = c.on_detect_answered(again, "", now(t=1501.0))
    assert commands(out) == []
    added = [s for s in c.state.subareas if s.ref_id == 7 and s.kind == "inspect"]
    assert len(added) == 1
    assert [r.request_id.split("/")[0] for r in asks(out)] == ["inspect:7"]  # flown next
    # The same report again (from the bus) adds nothing: never one target twice.
    c.on_detection(again, now(t=1502.0))
    assert sum(s.ref_id == 7 and s.kind == "inspect" for s in c.state.subareas) == 1
    assert not c.state.mission_done


def test_pieces_of_one_target_merged_by_the_detector_are_inspected_as_one():
    c, _ = planning(targets=4, gaps=0)
    first = c.state.subareas[0].ref_id  # being planned
    rest = [s.ref_id for s in c.state.subareas[1:]]
    whole = report(4, 0).targets
    # The target first asked about and another were one object: the pass under way counts
    # for it, and the piece's own is dropped.
    merged = {rest[0]: first}
    # Two others, neither begun, were one too: both passes (each from a piece's box) give way
    # to one from the whole target's box.
    merged[rest[2]] = rest[1]
    grown = whole[rest[1]].model_copy(update={"size_m": (30.0, 12.0, 3.0)})
    kept = [grown if t.id == rest[1] else t for t in whole if t.id not in merged]
    again = report(4, 0).model_copy(update={"seq": 1, "t_s": 950.0, "during": "inspection",
                                            "targets": kept, "merged": merged})
    c.on_detection(again, now(t=950.0))
    passes = {s.ref_id: s for s in c.state.subareas if s.kind == "inspect"}
    assert sorted(passes) == sorted([first, rest[1]])
    a, b = passes[rest[1]].lines[0]
    piece = inspection(whole[rest[1]], SPEC).lines[0]
    # along the whole target (16 m longer than the piece), not a piece
    assert math.dist(a[:2], b[:2]) == pytest.approx(math.dist(*[p[:2] for p in piece]) + 16.0)


def test_a_detector_that_does_not_answer_leaves_the_mission_to_end_with_what_it_has():
    c, req = planning()
    flown(c, fly_all(c, req))
    (cmd,) = commands(c.on_detect_answered(None, "timeout: no reply", now(t=1510.0)))
    assert cmd.kind == "mission_done"
    # and says what it missed: the mission is not complete
    assert c.status(1511.0).unfinished and "failed (timeout" in cmd.reason


@settings(max_examples=25)
@given(back_after_s=st.floats(0.0, 200.0), wait_s=st.floats(5.0, 100.0))
def test_a_missing_planner_is_asked_again_with_back_off_until_the_limit(back_after_s, wait_s):
    c, _ = handed_over(service_wait_s=wait_s)
    c.on_bathymetry(flat(), now())
    (req,) = asks(c.on_detection(report(1, 1), now()))
    t, asked_at = 900.0, [900.0]
    skipped = False
    while t < 900.0 + back_after_s and not skipped:
        out = c.on_plan_failed(req.request_id, "no_queryable", "nothing serves", now(t=t))
        assert c.awaiting_computation() or c.plans.job is None  # the wait is the backseat's time
        nxt = []
        while not nxt and t < 1500.0:
            t += 0.25
            out = c.on_tick(now(t=t))
            nxt = asks(out)
            skipped = any(s.status == "skipped" for s in c.state.subareas)
            if skipped:
                break
        if nxt:
            req = nxt[0]
            asked_at.append(t)
    gaps = np.diff(asked_at)
    # asked again only after each wait, the waits growing, never past the limit
    assert all(g >= 0.5 - 1e-9 for g in gaps)
    assert all(b >= a - 0.25 for a, b in itertools.pairwise(gaps))
    first = c.state.subareas[0]
    if back_after_s + 8.5 < wait_s:
        assert not skipped  # it came back in time: the subarea is still to be flown
        c.on_plan_reply(answer(req), now(t=t))
        assert first.status in ("planned", "pending") and first.reason == ""
    elif back_after_s > wait_s + 8.5:
        assert skipped
        sub = next(s for s in c.state.subareas if s.status == "skipped")
        assert "not there for" in sub.reason and sub.reason.endswith(f"{wait_s:g} s)")
        assert asked_at[-1] - 900.0 <= wait_s + 8.0 + 0.25


def test_no_survey_detection_within_the_limit_ends_the_mission_saying_why():
    c, _ = handed_over(report_wait_s=90.0)
    c.on_bathymetry(flat(), now())
    assert commands(c.on_tick(now(t=985.0))) == []  # still waiting, holding control
    assert c.awaiting_computation()
    (cmd,) = commands(c.on_tick(now(t=991.0)))
    assert cmd.kind == "mission_done" and "no detection within 91 s" in cmd.reason
    (why,) = c.status(992.0).unfinished
    assert "no soundings to find targets or gaps" in why
    assert c.state.subareas == [] and c.state.mission_done


def test_a_missing_detector_is_asked_again_then_the_mission_ends_with_what_it_has():
    c, req = planning(service_wait_s=20.0)
    out = flown(c, fly_all(c, req))
    assert len(detect_asks(out)) == 1
    t, asks_seen = 1500.0, 1
    while not c.state.mission_done:
        out = c.on_detect_answered(None, "no_queryable: nothing serves", now(t=t))
        while not detect_asks(out) and not c.state.mission_done and t < 1600.0:
            t += 0.25
            out = c.on_tick(now(t=t))
        asks_seen += bool(detect_asks(out))
        assert t < 1600.0
    assert 3 <= asks_seen <= 8  # 0.5, 1, 2, 4, 8 ... s apart, up to 20 s
    assert 1520.0 <= t <= 1530.0
    assert any("no detector for" in u for u in c.state.unfinished)
    # before the limit a detector that answers is heard as usual
    c2, req2 = planning()
    flown(c2, fly_all(c2, req2))
    c2.on_detect_answered(None, "no_queryable: nothing serves", now(t=1500.0))
    out = c2.on_tick(now(t=1501.0))
    assert detect_asks(out)
    again = report().model_copy(update={"seq": 1, "t_s": 1501.0, "during": "fill"})
    (cmd,) = commands(c2.on_detect_answered(again, "", now(t=1502.0)))
    assert cmd.kind == "mission_done" and c2.state.unfinished == []


def test_nothing_found_means_done_at_once():
    c, _ = handed_over()
    c.on_bathymetry(flat(), now())
    (cmd,) = commands(c.on_detection(report(0, 0), now()))
    assert cmd.kind == "mission_done"


# -- losing and taking back control --------------------------------------------------------


def heard(c: MissionCore, path_id: str | None, t: float, mode=Mode.LOITER) -> list:
    """The follower's progress, on `path_id`, at mission time t."""
    return c.on_progress(PathProgress(t_s=t, path_id=path_id, along_m=0, length_m=0,
                                      cross_track_m=0, queued=0), now(t=t, mode=mode))


def test_control_lost_is_taken_back_from_where_the_vehicle_is():
    c, req = planning()
    fly_all(c, req)
    out = c.on_event(event("setpoint_timeout", mode=Mode.LOITER),
                     now(mode=Mode.LOITER, n=50.0, e=60.0, depth=12.0, heading=2.0))
    hold = paths(out)[0]
    assert hold.mode == "replace" and np.allclose(hold.path.points[0], (50.0, 60.0, 12.0))
    assert commands(out) == []  # not before the follower is heard on the new hold
    assert [m.kind for m in commands(heard(c, hold.path.path_id, 900.5))] == ["request_control"]
    # nothing was flown: every subarea is planned again, from the new hold
    (again,) = asks(out)
    assert (again.start.north_m, again.start.east_m) == pytest.approx(
        tuple(hold.path.points[-1, :2]))


@settings(max_examples=30)
@given(stopped_s=st.floats(0.0, 100.0), answered_after_s=st.integers(0, 120))
def test_control_is_asked_only_with_a_live_follower_and_then_with_back_off(
        stopped_s, answered_after_s):
    c, req = planning()
    fly_all(c, req)
    hold = paths(c.on_event(event("setpoint_timeout", t=950.0, mode=Mode.LOITER),
                            now(t=950.0, mode=Mode.LOITER)))[0]
    # a stopped follower: nothing heard, then heard only on a path from before the loss
    t = 950.0
    requests = []
    while t < 950.0 + stopped_s:
        t += 1.0
        requests += commands(c.on_tick(now(t=t, mode=Mode.LOITER)))
    requests += commands(heard(c, "mission/old/1", t))
    assert requests == []
    # it comes back: asked at once, then again only after each doubled back-off, and no
    # more once the frontseat says BACKSEAT
    t0 = t + 1.0
    asked = []
    for k in range(200):
        t = t0 + k
        mode = Mode.BACKSEAT if k >= answered_after_s and asked else Mode.LOITER
        out = heard(c, hold.path.path_id, t, mode=mode)
        asked += [t for m in commands(out) if m.kind == "request_control"]
    assert asked[0] == t0
    gaps = np.diff(asked)
    assert all(g >= 5.0 - 1e-9 for g in gaps)
    assert all(b >= a for a, b in itertools.pairwise(gaps))
    assert asked[-1] <= t0 + answered_after_s


def test_control_is_asked_for_even_when_the_status_has_not_caught_up_with_the_loss():
    c, req = planning()
    fly_all(c, req)
    # the frontseat says the event first; its status of the same step comes after
    out = c.on_event(event("setpoint_timeout", t=950.0, mode=Mode.LOITER),
                     now(t=950.0, mode=Mode.BACKSEAT))
    hold = paths(out)[0]
    out = heard(c, hold.path.path_id, 950.0, mode=Mode.BACKSEAT)
    assert [m.kind for m in commands(out)] == ["request_control"]


def test_no_control_request_when_a_newer_status_says_backseat_again():
    c, req = planning()
    fly_all(c, req)
    c.on_event(event("setpoint_timeout", t=950.0, mode=Mode.LOITER), now(t=950.0))
    c.control.lose(950.0, "the frontseat took control")  # lost again, before any step
    c.plans.drop()
    out = c.on_tick(Now(t_s=951.0, compute_speed=50.0, nav=nav(t=951.0), frontseat=FrontseatStatus(
        t_s=951.0, mode=Mode.BACKSEAT, mode_since_s=950.5, mission_timeout_s=7200.0)))
    assert commands(out) == [] and paths(out)[0].mode == "replace"


def test_control_lost_during_a_query_drops_its_answer_and_plans_again():
    c, req = planning()
    c.on_event(event("setpoint_timeout", mode=Mode.LOITER), now(mode=Mode.LOITER))
    assert c.control.lost  # the query in flight is let finish
    out = c.on_plan_reply(answer(req), now(mode=Mode.LOITER, n=-20.0, e=3.0))
    sent = paths(out)
    assert [p.kind for p in sent] == ["hold"] and sent[0].mode == "replace"
    assert commands(heard(c, sent[0].path.path_id, 900.5))[0].kind == "request_control"
    (again,) = asks(out)
    assert again.goal == req.goal and again.request_id != req.request_id


def test_a_flown_subarea_stays_done_after_a_take_back():
    c, req = planning()
    out = c.on_plan_reply(answer(req), now())
    first = c.state.subareas[0]
    c.on_progress(PathProgress(t_s=1000, path_id=None, along_m=0, length_m=0,
                               cross_track_m=0, queued=0, done=first.path_ids), now())
    assert first.status == "done"
    (nxt,) = asks(out)
    c.on_plan_reply(answer(nxt), now())
    c.on_event(event("setpoint_timeout", mode=Mode.LOITER), now(mode=Mode.LOITER))
    assert [s.status for s in c.state.subareas] == ["done", "pending"]


# -- a restarted handler -------------------------------------------------------------------


def test_a_restarted_handler_takes_back_control_and_plans_what_is_left():
    c, req = planning()
    c.on_plan_reply(answer(req), now())
    first = c.state.subareas[0]
    c.on_progress(PathProgress(t_s=1000, path_id=None, along_m=0, length_m=0,
                               cross_track_m=0, queued=0, done=first.path_ids), now())
    saved = MissionCheckpoint.model_validate_json(c.state.model_dump_json())
    again = core(saved)
    assert again.stage is Stage.RESUMING
    assert again.on_tick(Now(t_s=1001.0, compute_speed=50.0)) == []  # no navigation yet
    out = again.on_tick(now(mode=Mode.LOITER, n=70.0, e=80.0))
    assert paths(out)[0].mode == "replace"
    assert commands(heard(again, paths(out)[0].path.path_id, 900.5))[0].kind == "request_control"
    assert asks(out) == []  # the retained bathymetry is on its way: the query waits for it
    (req2,) = asks(again.on_bathymetry(flat(), now(wall=0.2)))
    assert req2.bathymetry is not None
    assert [s.status for s in again.state.subareas] == ["done", "pending"]
    assert req2.goal.north_m == pytest.approx(again.state.subareas[1].lines[0][0][0])
    # every id it makes differs from those of the run before, which the follower has seen
    before = {i for s in c.state.subareas for i in s.path_ids}
    assert req2.request_id not in before
    assert not {p.path.path_id for p in paths(out)} & before


def test_a_restarted_handler_without_bathymetry_plans_after_a_moment():
    c, req = planning()
    again = core(MissionCheckpoint.model_validate_json(c.state.model_dump_json()))
    again.on_tick(now(wall=5.0))
    assert asks(again.on_tick(now(wall=5.5))) == []
    (late,) = asks(again.on_tick(now(wall=6.1)))
    assert late.bathymetry is None and late.goal == req.goal


def test_a_finished_mission_stays_finished_after_a_restart():
    again = core(MissionCheckpoint(handover_t_s=900.0, mission_done=True))
    assert again.phase is Phase.DONE
    assert again.on_tick(now()) == []
    assert again.on_event(event("setpoint_timeout", mode=Mode.LOITER), now()) == []


# -- what it tells -------------------------------------------------------------------------


def test_the_status_says_what_the_vehicle_is_flying_not_what_is_planned():
    c, req = planning()
    assert c.status(910.0).phase is Phase.PLANNING  # still on the hold
    sent = paths(c.on_plan_reply(answer(req), now()))
    line = sent[-1]
    c.on_progress(PathProgress(t_s=950, path_id=line.path.path_id, along_m=3.0, length_m=50,
                               cross_track_m=0, queued=0, done=[]), now())
    st = c.status(950.0)
    first = c.state.subareas[0]
    assert st.current == first.label
    assert st.phase is (Phase.INSPECTING if first.kind == "inspect" else Phase.FILLING)
    assert st.planning == c.state.subareas[1].label
    assert (st.subareas_total, st.subareas_done) == (2, 0)


# -- a slow planner --------------------------------------------------------------------------


def near_the_end(c: MissionCore) -> PathProgress:
    """The follower, almost at the end of everything queued."""
    last = c.ahead.sent[-1]
    return PathProgress(t_s=950.0, path_id=last.path_id, along_m=last.length_m - 2.0,
                        length_m=last.length_m, cross_track_m=0.0, queued=0)


def test_a_late_query_gets_a_circle_that_ends_where_the_plan_starts():
    c, req = planning()
    expected = c.plans.mission_s(1.0)
    c.on_progress(near_the_end(c), now(wall=0.0))
    # On time: nothing added, however often it is looked at.
    for k in range(8):
        assert paths(c.on_tick(now(compute_speed=1.0, wall=0.1 * k))) == []
    out = c.on_tick(now(compute_speed=1.0, wall=expected))
    (circle,) = paths(out)
    assert circle.kind == "hold" and circle.mode == "append"
    pts = circle.path.points
    start = np.array([req.start.north_m, req.start.east_m, req.start.depth_m])
    assert np.allclose(pts[0], start, atol=1e-6) and np.allclose(pts[-1], start, atol=1e-6)
    # It leaves and comes back heading the way the plan starts, and turns no tighter than
    # the vehicle can.
    heading = math.atan2(pts[1, 1] - pts[0, 1], pts[1, 0] - pts[0, 0])
    back = math.atan2(pts[-1, 1] - pts[-2, 1], pts[-1, 0] - pts[-2, 0])
    for h in (heading, back):
        assert abs((h - req.start.heading_rad + math.pi) % (2 * math.pi) - math.pi) < 0.1
    centre = pts[:, :2].mean(axis=0)
    assert np.linalg.norm(pts[:, :2] - centre, axis=1).min() >= SPEC.vehicle.min_turn_radius
    # One circle is enough for a while; the answer, when it comes, starts where it ends.
    assert paths(c.on_tick(now(compute_speed=1.0, wall=expected + 0.1))) == []
    out = c.on_plan_reply(answer(req), now(compute_speed=1.0, wall=expected + 5.0))
    transit = paths(out)[0]
    assert transit.kind == "transit"
    assert np.allclose(transit.path.points[0], pts[-1], atol=1e-6)


def test_holds_are_sized_from_the_planning_times_measured():
    c, req = planning()
    before = c.plans.mission_s(1.0)
    c.on_plan_reply(answer(req), now(wall=before * 3))  # three times slower than expected
    assert c.plans.mission_s(1.0) == pytest.approx(before * 3)
    assert c.plans.mission_s(50.0) == pytest.approx(before * 3 * 50.0)


def test_the_handler_awaits_computation_from_the_handover_while_it_plans():
    c = core()
    assert not c.awaiting_computation()  # the survey: nothing asked of anyone
    c.on_event(event("handover"), now())
    assert c.awaiting_computation()  # the detection
    c.on_bathymetry(flat(), now())
    (req,) = asks(c.on_detection(report(1, 1), now()))
    assert c.awaiting_computation()  # a plan
    out = c.on_plan_reply(answer(req), now())
    while asks(out):
        assert c.awaiting_computation()
        out = c.on_plan_reply(answer(asks(out)[0]), now())
    assert not c.awaiting_computation()  # all planned: flying
    c.on_progress(near_the_end(c), now())
    assert c.awaiting_computation()  # the end of the last path: "done" is near


@given(idle_after_s=st.floats(0.0, 30.0))
def test_a_follower_that_lost_its_paths_is_given_the_vehicle_back_from_where_it_is(
        idle_after_s):
    c, req = planning()
    sent = fly_all(c, req, t=910.0)
    assert sent
    # A restarted follower: nothing to fly, nothing done, heard at t.
    t = 910.0 + idle_after_s
    out = c.on_progress(PathProgress(t_s=t, path_id=None, along_m=0, length_m=0,
                                     cross_track_m=0, queued=0),
                        now(t=t, n=33.0, e=44.0, depth=9.0))
    if idle_after_s < 5.0:
        assert paths(out) == [] and not c.control.lost  # too soon: its paths may be on their way
        return
    hold = paths(out)[0]
    assert hold.mode == "replace" and np.allclose(hold.path.points[0], (33.0, 44.0, 9.0))
    assert all(s.status == "pending" for s in c.state.subareas)  # planned again
    assert asks(out)  # from the new hold


@given(lag_s=st.floats(0.0, 3.0))
def test_the_first_hold_starts_where_the_handover_says_however_late_the_navigation(lag_s):
    """At speed K the navigation the handler holds may be K times older than at speed 1:
    the first path starts where the frontseat says the vehicle was, so every speed flies the
    same mission."""
    c = core()
    ev = FrontseatEvent(t_s=900.0, kind="handover", mode=Mode.HANDOVER, deadline_s=910.0,
                        north_m=5.0, east_m=7.0, heading_rad=1.0)
    stale = now(t=900.0, n=5.0 - 1.5 * lag_s * math.cos(1.0),
                e=7.0 - 1.5 * lag_s * math.sin(1.0), heading=1.0)
    (hold,) = paths(c.on_event(ev, stale))
    assert np.allclose(hold.path.points[0], (5.0, 7.0, SPEC.survey.depth))
    d = hold.path.points[-1] - hold.path.points[0]
    assert math.atan2(d[1], d[0]) == pytest.approx(1.0)


def test_control_lost_while_the_planner_is_away_is_taken_back_at_once():
    c, req = planning()
    c.on_plan_failed(req.request_id, "no_queryable", "nothing serves", now(t=900.0))
    out = c.on_event(event("setpoint_timeout", t=900.2, mode=Mode.LOITER),
                     now(t=900.2, mode=Mode.LOITER, n=40.0, e=50.0))
    hold = paths(out)[0]  # not after the planner's back-off: now, from the vehicle
    assert hold.mode == "replace" and np.allclose(hold.path.points[0][:2], (40.0, 50.0))
    assert [m.kind for m in commands(heard(c, hold.path.path_id, 900.4))] == ["request_control"]


@settings(max_examples=30, deadline=None)
@given(after_s=st.floats(0.0, 30.0), wall_s=st.floats(0.0, 10.0))
def test_a_follower_still_on_a_replaced_path_missed_it_and_is_sent_a_fresh_hold(after_s,
                                                                                wall_s):
    """Cut off from the bus for a while (stopped past its session's lease), the follower
    never got the hold that replaced its paths: once that is clear (long after, in mission
    and in wall time), it is taken back again; before, it may just be a hop behind."""
    c, req = planning()
    sent = fly_all(c, req, t=910.0)
    out = c.on_event(event("setpoint_timeout", t=950.0, mode=Mode.LOITER),
                     now(t=950.0, mode=Mode.LOITER, n=40.0, e=50.0, wall=100.0))
    (hold,) = [p for p in paths(out) if p.mode == "replace"]
    old = sent[0].path.path_id
    t = 950.0 + after_s
    asked = asks(out)  # the take-back plans again from the vehicle
    here = now(t=t, mode=Mode.LOITER, n=41.0, e=52.0, wall=100.0 + wall_s)
    out = c.on_progress(PathProgress(t_s=t, path_id=old, along_m=1.0, length_m=50.0,
                                     cross_track_m=0.0, queued=3), here)
    for q in asked:  # a take-back waits for a question in flight
        out += c.on_plan_reply(answer(q), here)
    again = [p for p in paths(out) if p.mode == "replace"]
    missed = after_s >= 5.0 and wall_s >= 2.0
    assert bool(again) == missed
    if missed:
        assert again[0].path.path_id != hold.path.path_id
        assert np.allclose(again[0].path.points[0][:2], (41.0, 52.0))  # from where it is now
    # Heard on the hold it has: no such thing.
    later = c.on_progress(PathProgress(t_s=t + 40.0, path_id=(again or [hold])[0].path.path_id,
                                       along_m=1.0, length_m=50.0, cross_track_m=0.0,
                                       queued=0),
                          now(t=t + 40.0, mode=Mode.LOITER, wall=200.0))
    assert not [p for p in paths(later) if p.mode == "replace"]


def test_a_restarted_follower_is_known_by_its_new_epoch_at_once():
    c, req = planning()
    sent = fly_all(c, req, t=910.0)
    assert sent

    def said(epoch: str, t: float, path_id: str | None) -> list:
        return c.on_progress(PathProgress(t_s=t, path_id=path_id, along_m=1.0, length_m=50.0,
                                          cross_track_m=0.0, queued=0, epoch=epoch),
                             now(t=t, n=33.0, e=44.0, depth=9.0))

    assert paths(said("1.5", 910.5, sent[0].path.path_id)) == []
    assert paths(said("1.5", 911.0, None)) == []  # the same one, idle a moment: nothing
    assert not c.control.lost
    out = said("2.9", 911.2, None)  # a new process: at once, not after a wait
    hold = paths(out)[0]
    assert hold.mode == "replace" and np.allclose(hold.path.points[0], (33.0, 44.0, 9.0))
