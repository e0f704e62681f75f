"""The plan queries (plan_queue.py), on their own: one at a time from the tail to each line of
the job's subarea, answers sent on with their line, failures retried once with twice the
budget or skipped, a missing planner asked again with back-off, the times measured."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.mission import MissionCheckpoint, SubareaState
from schemas.planning import PathProgress, Pose
from services.mission_handler.actions import AskPlanner, Ids, Now, Outbox, SaveCheckpoint, SendPath
from services.mission_handler.follower_watch import FollowerWatch
from services.mission_handler.params import HandlerParams
from services.mission_handler.path_ahead import PathAhead
from services.mission_handler.plan_queue import PlanQueue
from services.mission_handler.subareas import line_heading
from services.mission_handler.tour import Tour
from tests.unit.services.mission_handler.test_mission_core import (
    SPEC,
    Quiet,
    answer,
    flat,
    report,
)

BUDGET = 1.0
A, B, C, D = (100.0, 0.0, 20.0), (200.0, 0.0, 20.0), (200.0, 60.0, 20.0), (100.0, 60.0, 20.0)


class Parts:
    def __init__(self, lines=((A, B), (C, D)), kind="fill", **params) -> None:
        log = Quiet()
        self.params = HandlerParams(mission=SPEC, plan_budget_s=BUDGET, **params)
        self.state = MissionCheckpoint()
        self.out = Outbox(self.state)
        self.ids = Ids(self.state)
        self.follower = FollowerWatch(log)
        self.ahead = PathAhead(SPEC, self.follower, self.ids, self.out, log)
        self.tour = Tour(self.state, SPEC, log)
        self.plans = PlanQueue(self.params, self.ahead, self.tour, self.ids, self.out, log)
        self.sub = SubareaState(label=f"{kind}:0", kind=kind, ref_id=0,
                                lines=[tuple(map(tuple, ln)) for ln in lines])
        self.state.subareas = [self.sub]
        # a long hold, due north from the origin: the path ahead needs no more for a while
        self.ahead.first_hold(Pose(north_m=0.0, east_m=0.0, depth_m=20.0, heading_rad=0.0),
                              None, 20.0, 60.0, at())
        self.out.take()

    def ask(self, now: Now | None = None) -> tuple[bool, list]:
        done = self.plans.next(now or at(), None, None)
        return done, self.out.take()


def at(t: float = 100.0, wall: float = 0.0, compute_speed: float = 1.0) -> Now:
    return Now(t_s=t, wall_s=wall, compute_speed=compute_speed)


def asks(actions) -> list:
    return [a.request for a in actions if isinstance(a, AskPlanner)]


def paths(actions) -> list:
    return [a.message for a in actions if isinstance(a, SendPath)]


def saves(actions) -> int:
    return sum(isinstance(a, SaveCheckpoint) for a in actions)


def pose_xyz(p: Pose) -> tuple[float, float, float]:
    return (p.north_m, p.east_m, p.depth_m)


# -- asking --------------------------------------------------------------------------------


def test_a_job_asks_for_the_way_from_the_tail_to_its_first_line_with_its_budget():
    p = Parts()
    p.plans.start(p.sub)
    assert p.plans.label == "fill:0" and not p.plans.asked()
    done, out = p.ask()
    assert not done
    (req,) = asks(out)
    assert paths(out) == []  # the path ahead was long enough
    assert pose_xyz(req.start) == pytest.approx(pose_xyz(p.ahead.tail))
    assert req.start.heading_rad == pytest.approx(p.ahead.tail.heading_rad)
    assert pose_xyz(req.goal) == pytest.approx(A)
    assert req.goal.heading_rad == pytest.approx(line_heading((A, B)))
    assert req.budget_s == BUDGET
    assert req.request_id.startswith("fill:0/") and req.seed == p.ids.seq
    assert p.plans.asked() and p.plans.job.asked == req.request_id


def test_a_query_carries_the_bathymetry_and_the_targets_as_obstacles():
    p = Parts()
    p.plans.start(p.sub)
    p.plans.next(at(), flat(), report(2, 0))
    (req,) = asks(p.out.take())
    assert req.bathymetry is not None and len(req.obstacles) == 2
    m = p.params.obstacle_margin_m
    assert req.obstacles[0].size_m == pytest.approx((14.0 + 2 * m, 12.0 + 2 * m))


def test_a_query_needing_more_path_ahead_extends_the_tail_first_and_starts_there():
    p = Parts()
    p.plans.start(p.sub)
    _, out = p.ask(at(compute_speed=100.0))  # 2.5 wall s are 250 mission s: far more
    (hold,) = paths(out)
    (req,) = asks(out)
    assert out.index(next(a for a in out if isinstance(a, SendPath))) < out.index(
        next(a for a in out if isinstance(a, AskPlanner)))
    assert pose_xyz(req.start) == pytest.approx(tuple(hold.path.points[-1]))


# -- answers -------------------------------------------------------------------------------


def test_a_reply_sends_the_transit_then_the_line_and_the_next_query_starts_at_its_end():
    p = Parts()
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    p.plans.answered(answer(req), at(wall=0.4), lost=False)
    transit, line = paths(p.out.take())
    assert transit.kind == "transit" and transit.path.path_id.startswith("fill:0/transit/")
    assert transit.path.path_id != req.request_id and transit.planning_s == pytest.approx(0.01)
    assert line.kind == "fill" and line.label == "fill:0"
    assert np.allclose(line.path.points[0], A) and np.allclose(line.path.points[-1], B)
    assert np.diff(line.path.points, axis=0).any(axis=1).all()
    assert p.plans.job.line == 1 and not p.plans.asked()
    assert p.ahead.sent_ids()[-2:] == [transit.path.path_id, line.path.path_id]
    done, out = p.ask()
    (nxt,) = asks(out)
    assert not done and pose_xyz(nxt.start) == pytest.approx(B)
    assert pose_xyz(nxt.goal) == pytest.approx(C) and nxt.budget_s == BUDGET


def test_the_last_line_sent_makes_the_subarea_planned_with_its_paths_and_saves():
    p = Parts()
    p.plans.start(p.sub)
    ids = []
    for _ in range(2):
        (req,) = asks(p.ask()[1])
        p.plans.answered(answer(req), at(), lost=False)
        ids += [m.path.path_id for m in paths(p.out.take())]
    done, out = p.ask()
    assert done and asks(out) == [] and saves(out) == 1
    assert p.sub.status == "planned" and p.sub.path_ids == ids and len(ids) == 4
    assert p.plans.job is None and p.plans.label is None


def test_an_answer_or_failure_of_a_question_no_longer_asked_is_ignored():
    p = Parts()
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    stale = answer(req).model_copy(update={"request_id": "fill:0/q0.1/999"})
    p.plans.answered(stale, at(), lost=False)
    p.plans.failed("fill:0/q0.1/999", "no_path", "x", at())
    assert p.out.take() == [] and p.plans.job.asked == req.request_id
    assert p.plans.walls == [] and p.plans.job.attempt == 1
    p.plans.answered(answer(req), at(), lost=False)  # the real one still counts
    assert len(paths(p.out.take())) == 2
    p.plans.answered(answer(req), at(), lost=False)  # and only once
    assert p.out.take() == []


def test_a_reply_while_control_is_lost_drops_the_job_but_uses_up_a_transit_id():
    p = Parts()
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    seq = p.ids.seq
    p.plans.answered(answer(req), at(wall=0.3), lost=True)
    assert p.out.take() == [] and p.plans.job is None
    assert p.ids.seq == seq + 1  # the transit's id was made, so the ids stay in order
    assert p.plans.walls == [pytest.approx(0.3)]
    assert p.sub.status == "pending"  # planned again from where the vehicle is
    p.plans.start(p.sub)
    (again,) = asks(p.ask()[1])
    assert int(again.request_id.rpartition("/")[2]) > seq + 1


# -- failures ------------------------------------------------------------------------------


def test_a_failure_is_retried_once_with_twice_the_budget_then_the_subarea_skipped():
    p = Parts()
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    p.plans.failed(req.request_id, "no_path", "boxed in", at())
    assert p.out.take() == [] and p.plans.job.attempt == 2
    (again,) = asks(p.ask()[1])
    assert again.budget_s == 2 * BUDGET and again.goal == req.goal
    assert again.request_id != req.request_id
    p.plans.failed(again.request_id, "timeout", "slow", at())
    out = p.out.take()
    assert saves(out) == 1 and p.plans.job is None
    assert p.sub.status == "skipped" and p.sub.reason == "planner: timeout: slow"


@pytest.mark.parametrize("reason", ["invalid_request", "goal_invalid"])
def test_a_failure_asking_again_cannot_mend_skips_at_once(reason):
    p = Parts()
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    p.plans.failed(req.request_id, reason, "no", at())
    assert p.plans.job is None and p.sub.status == "skipped"
    assert p.sub.reason == f"planner: {reason}: no"


def test_a_long_failure_detail_is_cut_in_the_reason():
    p = Parts()
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    p.plans.failed(req.request_id, "invalid_request", "x" * 2000, at())
    assert p.sub.status == "skipped" and len(p.sub.reason) <= 500


OUTCOMES = st.sampled_from(["ok", "no_path", "timeout", "invalid_request", "goal_invalid"])


@settings(max_examples=30)
@given(outcomes=st.lists(OUTCOMES, max_size=8), lines=st.integers(1, 3))
def test_any_failure_sequence_plans_each_line_or_skips_as_the_rules_say(outcomes, lines):
    """Every query either sends its line, is retried once at twice the budget, or skips the
    subarea; the budgets asked and the end are those of the rules, whatever comes back."""
    corners = [(100.0 + 50 * k, 30.0 * (k % 2), 20.0) for k in range(lines + 1)]
    p = Parts(lines=[(corners[k], (corners[k][0] + 20, corners[k][1] + 5, 20.0))
                     for k in range(lines)])
    p.plans.start(p.sub)
    script = list(outcomes)
    line = attempt = 0
    expect_end = "planned"
    while True:
        done, out = p.ask()
        if done:
            break
        (req,) = asks(out)
        assert req.budget_s == BUDGET * attempt + BUDGET  # 1 then 2
        assert pose_xyz(req.goal) == pytest.approx(p.sub.lines[line][0])
        what = script.pop(0) if script else "ok"
        if what == "ok":
            p.plans.answered(answer(req), at(), lost=False)
            line, attempt = line + 1, 0
            continue
        p.plans.failed(req.request_id, what, "d", at())
        if what in ("invalid_request", "goal_invalid") or attempt == 1:
            expect_end = "skipped"
            break
        attempt += 1
    assert p.sub.status == expect_end and p.plans.job is None
    if expect_end == "skipped":
        assert p.sub.reason == f"planner: {what}: d"
        assert len(p.ahead.sent_ids()) == 1 + 2 * line  # the lines sent stay sent
    else:
        assert len(p.sub.path_ids) == 2 * lines


# -- a missing planner ---------------------------------------------------------------------


@settings(max_examples=30)
@given(wait_s=st.floats(1.0, 100.0), late=st.lists(st.floats(0.0, 3.0), min_size=30,
                                                   max_size=30))
def test_a_missing_planner_is_asked_again_after_each_back_off_then_skipped(wait_s, late):
    """Asked again each time the back-off ends (or later): never during one, the budget
    and the attempt unchanged, until the wait has lasted `service_wait_s`."""
    p = Parts(service_wait_s=wait_s)
    p.plans.start(p.sub)
    t0 = t = 100.0
    (req,) = asks(p.ask(at(t))[1])
    for extra in late:
        p.plans.failed(req.request_id, "no_queryable", "nothing serves", at(t))
        if p.plans.job is None:
            break
        assert p.plans.job.attempt == 1 and not p.plans.asked()
        retry = p.plans.job.absent.retry_t_s
        assert retry > t
        assert p.plans.backing_off(t) and p.plans.backing_off((t + retry) / 2)
        assert not p.plans.backing_off(retry)
        t = retry + extra
        (req,) = asks(p.ask(at(t))[1])
        assert req.budget_s == BUDGET
    else:
        pytest.fail("never skipped")
    assert p.sub.status == "skipped" and t - t0 >= wait_s
    assert p.sub.reason == (f"planner: not there for {t - t0:.0f} s of mission time "
                            f"(the limit: {wait_s:g} s)")


def test_a_planner_back_before_the_limit_plans_as_usual():
    p = Parts(service_wait_s=30.0)
    p.plans.start(p.sub)
    (req,) = asks(p.ask(at(100.0))[1])
    p.plans.failed(req.request_id, "no_queryable", "", at(100.0))
    (req,) = asks(p.ask(at(100.5))[1])
    p.plans.answered(answer(req), at(100.6), lost=False)
    assert p.plans.job.absent is None and not p.plans.backing_off(100.6)
    assert len(paths(p.out.take())) == 2


def test_a_real_failure_after_an_absence_counts_as_the_first_attempt():
    p = Parts(service_wait_s=30.0)
    p.plans.start(p.sub)
    (req,) = asks(p.ask(at(100.0))[1])
    p.plans.failed(req.request_id, "no_queryable", "", at(100.0))
    (req,) = asks(p.ask(at(100.5))[1])
    p.plans.failed(req.request_id, "no_path", "", at(100.6))
    assert p.plans.job.absent is None and p.plans.job.attempt == 2
    assert not p.plans.backing_off(100.6)


def test_no_job_no_back_off():
    assert not Parts().plans.backing_off(0.0)


# -- the planning times measured -----------------------------------------------------------


@settings(max_examples=30)
@given(walls=st.lists(st.floats(0.0, 30.0), max_size=12), failed=st.lists(st.booleans(),
                                                                           min_size=12,
                                                                           max_size=12))
def test_holds_are_sized_for_the_slowest_of_the_latest_five_queries(walls, failed):
    p = Parts(lines=[((100.0 + 10 * k, 0.0, 20.0), (100.0 + 10 * k, 5.0, 20.0))
                     for k in range(13)])
    p.plans.start(p.sub)
    wall = 0.0
    for w, fail in zip(walls, failed, strict=False):
        (req,) = asks(p.ask(at(wall=wall))[1])
        wall += w
        if fail:
            p.plans.failed(req.request_id, "no_path", "", at(wall=wall))
            p.plans.job.attempt = 1  # keep it from skipping: only the time matters here
        else:
            p.plans.answered(answer(req), at(wall=wall), lost=False)
    latest = walls[-5:]
    assert p.plans.walls == pytest.approx(latest)
    expected = max([BUDGET + 1.5, *latest])
    assert p.plans.expected_wall_s() == pytest.approx(expected)
    assert p.plans.mission_s(7.0) == pytest.approx(expected * 7.0)


def test_an_answer_from_before_the_ask_by_the_wall_clock_counts_as_no_time():
    p = Parts()
    p.plans.start(p.sub)
    (req,) = asks(p.ask(at(wall=10.0))[1])
    p.plans.answered(answer(req), at(wall=9.0), lost=False)
    assert p.plans.walls == [0.0]


# -- lines that need no query --------------------------------------------------------------


def test_a_subarea_starting_at_the_tail_is_sent_without_a_query():
    p = Parts()
    t = p.ahead.tail
    here = (t.north_m, t.east_m, t.depth_m)
    p.sub.lines = [(here, (t.north_m + 80.0, t.east_m, t.depth_m))]
    p.plans.start(p.sub)
    done, out = p.ask()
    assert done and asks(out) == []
    (line,) = paths(out)
    assert np.allclose(line.path.points[0], here) and p.sub.status == "planned"
    assert p.sub.path_ids == [line.path.path_id]


def test_a_line_starting_where_the_last_one_ends_is_sent_without_a_query():
    p = Parts(lines=[(A, B), (B, C)])
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    p.plans.answered(answer(req), at(), lost=False)
    p.out.take()
    done, out = p.ask()
    assert done and asks(out) == []
    (line,) = paths(out)
    assert np.allclose(line.path.points[0], B) and np.allclose(line.path.points[-1], C)
    assert len(p.sub.path_ids) == 3


def test_a_line_starting_where_the_last_one_ends_needs_no_hold_first():
    """BUG (reported to the lead): `next()` keeps the path ahead (`keep_ahead`) before it
    checks whether the line starts at the tail. When the path ahead is short of a query's
    time, a hold is appended first, the tail moves off the line's start, and a query is made
    for a transit back to it: a needless hold, a needless query, a detour. Sending the line
    needs no query, so nothing should be added before it (check the tail first, keep the
    path ahead only before a query). Fill lanes are at least 1 m apart and an inspection has
    one line, so today only a subarea that begins where the path ahead ends can meet it."""
    p = Parts(lines=[(A, B), (B, C)])
    p.plans.start(p.sub)
    fast = at(compute_speed=100.0)  # a query costs 250 mission s: more than the line lasts
    (req,) = asks(p.ask(fast)[1])
    p.plans.answered(answer(req), fast, lost=False)
    p.out.take()
    line = p.ahead.sent[-1]  # the follower is already well along the line
    p.follower.on_progress(PathProgress(t_s=100.0, path_id=line.path_id, along_m=50.0,
                                        length_m=line.length_m, cross_track_m=0.0, queued=0))
    done, out = p.ask(fast)
    assert [m.kind for m in paths(out)] == ["fill"]  # the line, and no hold before it
    assert done and asks(out) == []


def test_a_line_starting_a_metre_or_more_from_the_tail_is_asked_for():
    p = Parts(lines=[(A, B), ((B[0] + 1.5, B[1], B[2]), C)])
    p.plans.start(p.sub)
    (req,) = asks(p.ask()[1])
    p.plans.answered(answer(req), at(), lost=False)
    p.out.take()
    done, out = p.ask()
    assert not done and len(asks(out)) == 1
    assert math.dist(pose_xyz(asks(out)[0].start), B) < 1e-6
