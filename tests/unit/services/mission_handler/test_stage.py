"""The mission's stages (stage.py): the transitions allowed, the phase each shows, and a whole
mission core driven by random inputs, which must only ever make those transitions."""

from __future__ import annotations

import itertools
import math
from collections import deque

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from schemas.detection import DetectedTarget, DetectionReport
from schemas.frontseat import FrontseatEvent, FrontseatStatus, Mode
from schemas.mission import MissionCheckpoint, Phase
from schemas.planning import PathProgress
from services.mission_handler.actions import (
    AskDetector,
    AskPlanner,
    Now,
    SaveCheckpoint,
    SendCommand,
    SendPath,
)
from services.mission_handler.stage import TRANSITIONS, Stage, StageError, check, phase
from tests.unit.services.mission_handler.test_mission_core import answer, core, flat, nav, report


def reachable(start: Stage) -> set[Stage]:
    seen, todo = {start}, deque([start])
    while todo:
        for nxt in TRANSITIONS[todo.popleft()]:
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def test_every_stage_but_resuming_is_reachable_from_waiting():
    assert reachable(Stage.WAITING) == set(Stage) - {Stage.RESUMING}


def test_a_resumed_mission_reaches_every_stage_after_the_handover():
    assert reachable(Stage.RESUMING) == {Stage.RESUMING, Stage.DETECTING, Stage.PLANNING,
                                         Stage.FLYING, Stage.DONE}


@pytest.mark.parametrize("stage", list(Stage))
def test_every_stage_can_end_in_done(stage):
    assert Stage.DONE in reachable(stage)


@pytest.mark.parametrize("stage", list(Stage))
def test_done_has_no_way_out(stage):
    with pytest.raises(StageError):
        check(Stage.DONE, stage)


@pytest.mark.parametrize("stage", list(Stage))
def test_nothing_goes_back_to_waiting_or_resuming_nor_stays_where_it_is(stage):
    for back in (Stage.WAITING, Stage.RESUMING, stage):
        with pytest.raises(StageError):
            check(stage, back)


def test_check_refuses_exactly_the_pairs_not_in_the_transitions():
    """Every pair of stages (all 49, rather than a sample)."""
    for before, after in itertools.product(Stage, repeat=2):
        if after in TRANSITIONS[before]:
            check(before, after)
        else:
            with pytest.raises(StageError, match=f"from {before} to {after}"):
                check(before, after)


@pytest.mark.parametrize(("before", "after"), [
    (Stage.WAITING, Stage.PLANNING), (Stage.HANDOVER, Stage.PLANNING),
    (Stage.PLANNING, Stage.DONE), (Stage.FLYING, Stage.DETECTING)])
def test_no_stage_is_skipped(before, after):
    with pytest.raises(StageError):
        check(before, after)


@pytest.mark.parametrize(("stage", "kind", "shown"), [
    (Stage.WAITING, None, Phase.WAITING), (Stage.WAITING, "inspect", Phase.WAITING),
    (Stage.RESUMING, "fill", Phase.WAITING), (Stage.HANDOVER, None, Phase.HANDOVER),
    (Stage.DETECTING, "inspect", Phase.HANDOVER), (Stage.PLANNING, None, Phase.PLANNING),
    (Stage.PLANNING, "inspect", Phase.INSPECTING), (Stage.PLANNING, "fill", Phase.FILLING),
    (Stage.FLYING, None, Phase.PLANNING), (Stage.FLYING, "inspect", Phase.INSPECTING),
    (Stage.FLYING, "fill", Phase.FILLING), (Stage.DONE, None, Phase.DONE),
    (Stage.DONE, "fill", Phase.DONE)])
def test_the_phase_shown_for_each_stage(stage, kind, shown):
    assert phase(stage, kind) is shown


# -- a whole core, driven at random ------------------------------------------------------


def pool_target(i: int) -> DetectedTarget:
    return DetectedTarget(id=i, center_m=(120.0 + 60 * i, 180.0 + 25 * (i % 2)),
                          size_m=(14.0, 10.0, 3.0), yaw_rad=0.3 * i, top_depth_m=40.0,
                          points=200)


_OP = {
    # the answer to the query in flight, now and then to the first ever asked (stale)
    "plan_reply": st.tuples(st.just("plan_reply"), st.sampled_from([True, True, True, False])),
    "progress": st.tuples(st.just("progress"), st.integers(0, 3), st.floats(0.0, 1.0)),
    "tick": st.tuples(st.just("tick"), st.floats(0.0, 30.0), st.floats(0.0, 3.0), st.booleans()),
    "restart_handler": st.tuples(st.just("restart_handler")),
    "handover": st.tuples(st.just("handover"), st.booleans()),
    "bathymetry": st.tuples(st.just("bathymetry")),
    "detection": st.tuples(st.just("detection"), st.integers(0, 3), st.integers(0, 2),
                           st.booleans()),
    "update": st.tuples(st.just("update"), st.sets(st.integers(0, 5), max_size=5),
                        st.booleans()),
    "plan_fail": st.tuples(st.just("plan_fail"), st.sampled_from(
        ["no_path", "timeout", "invalid_request", "goal_invalid", "no_queryable"])),
    "detect_answer": st.tuples(st.just("detect_answer"), st.sampled_from(
        ["report", "report", "timeout", "no_queryable: x"])),
    "idle": st.tuples(st.just("idle"), st.booleans()),
    "lost": st.tuples(st.just("lost"), st.sampled_from(["setpoint_timeout", "deadline_missed"])),
    "mode": st.tuples(st.just("mode"), st.sampled_from([Mode.BACKSEAT, Mode.LOITER,
                                                        Mode.SURFACE])),
}
# What a mission mostly is (answers, progress, time passing) more often than what goes wrong.
_WEIGHTS = {"plan_reply": 8, "progress": 8, "tick": 4, "detect_answer": 3, "restart_handler": 1,
            "handover": 1, "bathymetry": 1, "detection": 1, "update": 1, "plan_fail": 2,
            "idle": 1, "lost": 1, "mode": 1}
OPS = st.sampled_from([k for k, n in _WEIGHTS.items() for _ in range(n)]).flatmap(_OP.get)
PROLOGUES = {
    "none": [],
    "handed_over": [("handover", True)],
    "detected": [("handover", True), ("bathymetry",), ("detection", 2, 1, False)],
}


class Driver:
    """Feeds a core and keeps what a bus would: the queries in flight, the paths sent, what
    the follower has flown."""

    def __init__(self) -> None:
        self.params = dict(service_wait_s=20.0, report_wait_s=120.0)
        self.c = core(**self.params)
        self.t, self.wall, self.mode = 900.0, 0.0, Mode.SURVEY
        self.plan_asked: list[str] = []  # every plan request seen, the newest last
        self.in_flight: str | None = None  # the one not answered yet
        self.requests: dict[str, object] = {}
        self.detect_in_flight = False
        self.sent: list[str] = []  # every path sent since the last replacement, in order
        self.flown = 0  # how many of them the follower finished
        self.done: list[str] = []  # what the follower says it finished
        self.epoch = 1
        self.seq = -1
        self.end: tuple[float, ...] | None = None  # where the last path sent ends
        self.said_done = False
        self.nav = True
        self.fed = False

    def now(self, with_nav: bool = True) -> Now:
        status = FrontseatStatus(t_s=self.t, mode=self.mode, mode_since_s=0.0,
                                 mission_timeout_s=1e5)
        return Now(t_s=self.t, compute_speed=10.0, wall_s=self.wall, frontseat=status,
                   nav=nav(n=20.0, e=30.0, heading=0.5, t=self.t) if with_nav else None)

    def took(self, actions) -> None:
        self.fed = True  # the core was given this input
        finished = self.c.state.mission_done and self.said_done
        for a in actions:
            if finished:  # once "mission done" is said, only saves
                assert isinstance(a, SaveCheckpoint)
            if isinstance(a, AskPlanner):
                # one query at a time: a new one only once the last was answered
                assert self.in_flight is None
                req = a.request
                self.in_flight = req.request_id
                self.plan_asked.append(req.request_id)
                self.requests[req.request_id] = req
                # asked from where the path ahead ends
                assert self.end is not None and math.dist(
                    (req.start.north_m, req.start.east_m, req.start.depth_m), self.end) < 1e-6
            elif isinstance(a, AskDetector):
                assert not self.detect_in_flight  # one at a time
                self.detect_in_flight = True
            elif isinstance(a, SendPath):
                m = a.message
                if m.mode == "replace":
                    self.sent, self.flown = [], 0
                else:  # the follower's queue runs on without a jump
                    assert self.end is not None
                    assert math.dist(tuple(m.path.points[0]), self.end) < 1.0
                self.sent.append(m.path.path_id)
                self.end = tuple(m.path.points[-1])
            elif isinstance(a, SendCommand) and a.message.kind == "mission_done":
                assert not self.said_done  # said once
                self.said_done = True
                # and only once nothing is left to fly, nor a pass to look at
                assert not self.detect_in_flight and not self.c.detects.busy
                assert all(s.status in ("done", "skipped") for s in self.c.state.subareas)
            elif isinstance(a, SendCommand):
                assert self.mode not in (Mode.SURFACE, Mode.ENDED)

    def report(self, targets, gaps: int = 0, merged=None) -> DetectionReport:
        self.seq += 1
        r = report(0, gaps)
        return r.model_copy(update={
            "seq": self.seq, "t_s": self.t, "during": "survey" if self.seq == 0 else "fill",
            "targets": [pool_target(i) for i in sorted(targets)], "merged": merged or {}})

    def step(self, op) -> None:
        c, kind = self.c, op[0]
        self.fed = False  # an answer to no question, say, is not given
        self.nav = kind != "handover" or op[1]  # whether this input comes with navigation
        if kind == "restart_handler":  # killed and started again from its checkpoint
            saved = MissionCheckpoint.model_validate_json(c.state.model_dump_json())
            self.c = core(saved, **self.params)
            self.said_done = saved.mission_done
            self.in_flight, self.detect_in_flight = None, False
            self.took(self.c.on_tick(self.now()))
        elif kind == "handover":
            ev = FrontseatEvent(t_s=self.t, kind="handover", mode=Mode.HANDOVER,
                                deadline_s=self.t + 10.0,
                                north_m=5.0 if op[1] else None, east_m=7.0,
                                heading_rad=1.0)
            self.mode = Mode.HANDOVER
            self.took(c.on_event(ev, self.now(with_nav=op[1])))
        elif kind == "bathymetry":
            self.took(c.on_bathymetry(flat(), self.now()))
        elif kind == "detection":
            _, n, gaps, again = op
            if again and self.seq >= 0:
                self.seq -= 1  # the same report again, from the bus
            self.took(c.on_detection(self.report(range(n), gaps), self.now()))
        elif kind == "update":
            _, ids, merge = op
            merged = {}
            if merge and len(ids) >= 2:
                a, b = sorted(ids)[:2]
                merged, ids = {a: b}, ids - {a}
            self.took(c.on_detection(self.report(ids, 0, merged), self.now()))
        elif kind == "plan_reply":
            if not self.plan_asked:
                return
            rid = self.in_flight if op[1] and self.in_flight else self.plan_asked[0]
            if rid == self.in_flight:
                self.in_flight = None
            self.took(c.on_plan_reply(answer(self.requests[rid]), self.now()))
        elif kind == "plan_fail":
            if self.in_flight is None:
                return
            rid, self.in_flight = self.in_flight, None
            self.took(c.on_plan_failed(rid, op[1], "random", self.now()))
        elif kind == "detect_answer":
            if not self.detect_in_flight:
                return
            self.detect_in_flight = False
            if op[1] == "report":
                ids = {t.id for t in (c.state.detection.targets if c.state.detection else [])}
                self.took(c.on_detect_answered(self.report(ids), "", self.now()))
            else:
                self.took(c.on_detect_answered(None, op[1], self.now()))
        elif kind == "progress":
            _, more, along = op
            self.flown = min(self.flown + more, len(self.sent))
            self.done += [p for p in self.sent[:self.flown] if p not in self.done]
            on = self.sent[self.flown] if self.flown < len(self.sent) else None
            pr = PathProgress(t_s=self.t, path_id=on, along_m=along * 40.0, length_m=40.0,
                              cross_track_m=0.0, queued=max(len(self.sent) - self.flown - 1, 0),
                              done=list(self.done), epoch=str(self.epoch))
            self.took(c.on_progress(pr, self.now()))
        elif kind == "idle":
            if op[1]:  # a restarted follower: a new epoch, nothing done, nothing to fly
                self.epoch += 1
                self.done, self.sent, self.flown = [], [], 0
            pr = PathProgress(t_s=self.t, path_id=None, along_m=0.0, length_m=0.0,
                              cross_track_m=0.0, queued=0, done=list(self.done),
                              epoch=str(self.epoch))
            self.took(c.on_progress(pr, self.now()))
        elif kind == "lost":
            self.mode = Mode.LOITER
            ev = FrontseatEvent(t_s=self.t, kind=op[1], mode=Mode.LOITER)
            self.took(c.on_event(ev, self.now()))
        elif kind == "mode":
            self.mode = op[1]
            self.took(c.on_tick(self.now()))
        elif kind == "tick":
            _, dt, dwall, with_nav = op
            self.t += dt
            self.wall += dwall
            self.nav = with_nav
            self.took(c.on_tick(self.now(with_nav)))


FLOWN = [("progress", 3, 0.5)] * 8
WHOLE_MISSION = [*[("plan_reply", True)] * 6, *FLOWN, ("detect_answer", "report"), *FLOWN,
                 ("detect_answer", "report"), *FLOWN, ("detect_answer", "report")]


@settings(max_examples=30, deadline=None)
@given(start=st.sampled_from(list(PROLOGUES)), ops=st.lists(OPS, min_size=20, max_size=45))
@example(start="detected", ops=WHOLE_MISSION)
@example(start="detected", ops=[("lost", "setpoint_timeout"), ("plan_reply", True),
                                ("progress", 0, 0.1), *WHOLE_MISSION])
@example(start="detected", ops=[("restart_handler",), ("bathymetry",), *WHOLE_MISSION])
@example(start="handed_over", ops=[("tick", 30.0, 1.0, True)] * 5)  # no detection: done
# Lost while the survey's detection was awaited, then an answer to no query (not given):
# the take-back comes with the next input that is.
@example(start="none", ops=[
    ("progress", 1, 0.5), ("restart_handler",), ("plan_reply", True), ("handover", False),
    ("plan_fail", "goal_invalid"), ("progress", 0, 0.23), ("plan_reply", True),
    ("progress", 2, 0.65), ("plan_reply", True), ("update", {2}, True), ("progress", 3, 0.0),
    ("detection", 3, 0, False), ("progress", 0, 0.56), ("plan_reply", True),
    ("lost", "deadline_missed"), ("progress", 3, 0.74), ("tick", 0.0, 2.04, False),
    ("detect_answer", "no_queryable: x"), ("progress", 3, 0.54), ("plan_reply", False),
    ("plan_reply", False), ("plan_reply", False)])
def test_a_core_fed_anything_makes_only_allowed_transitions_and_keeps_its_word(start, ops):
    """Whatever comes, in whatever order: no transition outside the table (a StageError),
    the stage is DONE exactly when the mission is done once handed over, "done" is never
    taken back, every subarea's status is one the mission knows and a done one stays
    done; besides, one plan and one detection query at a time, each plan asked from where
    the path ahead ends, the follower's queue without jumps, control lost taken back at
    once (unless a plan query is out), and "mission done" said once, only with nothing left
    to fly or look at."""
    d = Driver()
    ever_done = False
    done_labels: set[str] = set()
    for op in [*PROLOGUES[start], *ops]:
        d.step(op)
        c = d.c
        st_ = c.state
        if st_.handover_t_s is None:
            assert c.stage is Stage.WAITING and not st_.mission_done
        else:
            assert (c.stage is Stage.DONE) == st_.mission_done
        if ever_done:
            assert st_.mission_done
        ever_done = st_.mission_done
        by_label = {s.label: s for s in st_.subareas}
        assert len(by_label) == len(st_.subareas)  # never one subarea twice
        assert all(s.status in ("pending", "planned", "done", "skipped")
                   for s in st_.subareas)
        for label in done_labels:
            assert by_label[label].status == "done"
        done_labels |= {s.label for s in st_.subareas if s.status == "done"}
        # what is shown agrees with the stage
        assert (c.phase is Phase.DONE) == (c.stage is Stage.DONE)
        if d.fed and d.nav and c.stage in (Stage.PLANNING, Stage.FLYING) \
                and not c.plans.asked():
            assert not c.control.lost  # taken back from where the vehicle is
        assert math.isfinite(c.ahead.ahead_s())
