"""The frontseat protocol on its own, driven through its transitions as either frontseat drives
it: ours by setpoints and its own deadlines, DUNE's bridge by what DUNE says (a Reference
followed, its maneuver ended). No vehicle, no bus."""

from __future__ import annotations

from typing import get_args

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.frontseat import EventKind, Mode
from schemas.nav import Setpoint
from schemas.scenario import Scenario
from sim_frontseat.protocol.modes import LOSS, ControlRequest, FrontseatProtocol

SCENARIO = Scenario.model_validate({"survey": {"depth": 6.0},
                                    "frontseat": {"handover_deadline": 10.0,
                                                  "setpoint_timeout": 3.0,
                                                  "mission_timeout": 600.0}})
TIMEOUT = SCENARIO.frontseat.mission_timeout
# Every change of mode the protocol may make (design 4.4).
EDGES = {
    Mode.DIVE: {Mode.SURVEY, Mode.HANDOVER, Mode.SURFACE},
    Mode.SURVEY: {Mode.HANDOVER, Mode.SURFACE},
    Mode.HANDOVER: {Mode.BACKSEAT, Mode.LOITER, Mode.SURFACE},
    Mode.BACKSEAT: {Mode.LOITER, Mode.SURFACE},
    Mode.LOITER: {Mode.BACKSEAT, Mode.SURFACE},
    Mode.SURFACE: {Mode.ENDED},
    Mode.ENDED: set(),
}


def setpoint(valid: bool = True) -> Setpoint:
    if not valid:  # what the bus would refuse, reaching the frontseat anyway
        return Setpoint.model_construct(t_s=0.0, heading_rad=float("nan"), depth_m=5.0,
                                        surge_mps=1.0)
    return Setpoint(t_s=0.0, heading_rad=0.5, depth_m=5.0, surge_mps=1.0)


def offer(p: FrontseatProtocol, t: float, valid: bool = True, clamped: bool = False) -> str:
    """A setpoint as our frontseat takes it: screened, then the grant, then the vehicle."""
    screened = p.screen(t, setpoint(valid))
    if screened != "taken":
        return screened
    p.grant(t, "first valid setpoint", handover="first valid setpoint from the backseat")
    return p.accepted(t, clamped)


def at_handover(t: float = 100.0) -> FrontseatProtocol:
    p = FrontseatProtocol(SCENARIO)
    p.on_depth(30.0, 5.8)
    p.survey_done(t, "last survey lane flown", "waiting for the backseat",
                  north_m=1.0, east_m=2.0, heading_rad=0.3)
    return p


def kinds(p: FrontseatProtocol) -> list[str]:
    return [e.kind for e in p.take_events()]


# -- each transition, and what it says -------------------------------------------------------

def test_dive_survey_and_the_handover_with_its_deadline_and_where_the_vehicle_is():
    p = FrontseatProtocol(SCENARIO)
    p.on_depth(10.0, 5.0)  # not there yet
    assert p.mode is Mode.DIVE
    p.on_depth(20.0, 5.6, by="DUNE's navigation")
    assert p.timeline[-1].reason == "survey depth reached (DUNE's navigation)"
    p.survey_done(200.0, "last survey lane flown", "waiting for the backseat",
                  north_m=1.0, east_m=2.0, heading_rad=0.3)
    assert [(e.mode, e.reason) for e in p.timeline] == [
        (Mode.DIVE, "mission start"), (Mode.SURVEY, "survey depth reached (DUNE's navigation)"),
        (Mode.HANDOVER, "survey done; waiting for the backseat")]
    evs = p.take_events()
    assert [e.kind for e in evs] == ["mode_change", "survey_done", "handover"]
    assert evs[1].reason == "last survey lane flown"
    handover = evs[2]
    assert handover.deadline_s == 210.0 and handover.previous_mode is Mode.SURVEY
    assert (handover.north_m, handover.east_m, handover.heading_rad) == (1.0, 2.0, 0.3)
    assert (handover.survey_depth_m, handover.survey_speed_mps) == (6.0, SCENARIO.vehicle.speed)
    status = p.status(201.0)
    assert status.mode is Mode.HANDOVER and status.handover_deadline_s == 210.0


def test_the_first_valid_setpoint_in_handover_takes_control():
    p = at_handover()
    p.take_events()
    assert offer(p, 101.0, valid=False) == "rejected"
    assert p.mode is Mode.HANDOVER  # an invalid one does not
    assert offer(p, 102.0, clamped=True) == "clamped"
    assert p.mode is Mode.BACKSEAT and kinds(p) == ["control_granted"]
    assert p.timeline[-1].reason == "first valid setpoint from the backseat"
    assert p.status(102.0).handover_deadline_s is None
    c = p.counts
    assert (c.accepted, c.rejected, c.clamped, c.ignored) == (1, 1, 1, 0)


def test_our_deadlines_the_missed_handover_and_the_silent_backseat():
    p = at_handover(100.0)
    assert not p.keep_deadlines(110.0)  # the deadline itself is still in time
    assert p.keep_deadlines(110.1) and p.mode is Mode.LOITER
    assert p.timeline[-1].reason == "no valid setpoint within the handover deadline (10 s)"
    assert kinds(p)[-1] == "deadline_missed"
    q = at_handover(100.0)
    offer(q, 101.0)
    assert not q.keep_deadlines(104.0)
    assert q.keep_deadlines(104.1) and q.mode is Mode.LOITER
    assert q.timeline[-1].reason == "no setpoint for 3 s"
    assert kinds(q)[-1] == "setpoint_timeout"


def test_a_request_arms_the_grant_and_only_a_setpoint_after_it_takes_control():
    p = at_handover()
    p.keep_deadlines(111.0)
    assert offer(p, 112.0) == "ignored"  # no request: the backseat is not in control
    p.take_events()
    assert p.request_control(113.0, "plan ready") is ControlRequest.ARMED
    assert p.request_control(113.5, "again") is ControlRequest.ARMED_ALREADY
    assert p.mode is Mode.LOITER and p.status(113.5).control_requested
    assert kinds(p) == ["control_requested"]  # asked once, said once
    assert offer(p, 114.0) == "accepted"
    assert p.mode is Mode.BACKSEAT and not p.control_requested
    assert p.timeline[-1].reason == "first valid setpoint after the request (plan ready)"
    assert p.request_control(115.0) is ControlRequest.REFUSED  # in control already
    assert p.take_events()[-1].reason == "cannot grant control in BACKSEAT"
    assert p.counts.ignored == 1


def test_dune_grants_on_its_evidence_and_takes_control_back_by_its_own_timeout():
    p = at_handover()
    assert p.request_control(101.0) is ControlRequest.HANDOVER  # nothing to arm
    assert p.grant(102.0, "DUNE follows the first Reference")
    assert p.timeline[-1].reason == "DUNE follows the first Reference"
    with pytest.raises(ValueError):
        p.lose_control(150.0, "deadline_missed", "not in HANDOVER")
    p.lose_control(150.0, "setpoint_timeout", "DUNE's plan ended")
    assert p.mode is Mode.LOITER and p.timeline[-1].reason == "DUNE's plan ended"
    p.request_control(151.0, "r")
    assert p.requested_s == 151.0
    p.withdraw_request(162.0, "DUNE did not start it")
    assert not p.control_requested and not p.grant(163.0, "DUNE follows the first Reference")
    assert p.mode is Mode.LOITER
    assert kinds(p)[-2:] == ["control_requested", "control_refused"]


def test_mission_done_surfaces_only_once_the_backseat_had_its_turn():
    p = FrontseatProtocol(SCENARIO)
    assert not p.mission_done(10.0, "early")
    assert p.mode is Mode.DIVE and p.take_events()[-1].reason == "mission done refused in DIVE"
    p = at_handover()
    assert p.mission_done(120.0)
    assert p.timeline[-1].reason == "backseat mission done"
    p = at_handover()
    offer(p, 101.0)
    assert p.mission_done(130.0, "all done")
    assert p.timeline[-1].reason == "backseat mission done: all done"
    assert kinds(p)[-1] == "mission_done"
    p.on_depth(140.0, 0.5)
    assert p.mode is Mode.SURFACE
    p.on_depth(150.0, 0.1)
    assert p.mode is Mode.ENDED and p.timeline[-1].reason == "on the surface"


def test_the_mission_timer_wins_over_a_request_and_a_grant_at_its_end():
    p = at_handover()
    p.keep_deadlines(111.0)
    assert p.request_control(TIMEOUT - 1.0) is ControlRequest.ARMED
    assert offer(p, TIMEOUT) == "ignored"  # the timer ran out: no grant from LOITER,
    assert not p.grant(TIMEOUT, "DUNE follows the first Reference")  # whoever tells it
    assert p.mode is Mode.LOITER
    assert p.request_control(TIMEOUT + 0.1) is ControlRequest.REFUSED
    assert p.mission_timer(TIMEOUT + 0.1)
    assert not p.mission_timer(TIMEOUT + 1.0)  # once
    assert p.mode is Mode.SURFACE
    assert p.timeline[-1].reason == "mission timer (600 s) ran out"


def test_a_failed_survey_surfaces():
    p = FrontseatProtocol(SCENARIO)
    p.abort_survey(20.0, "DUNE's plan auv-survey ended (failure) before the survey's end")
    assert p.mode is Mode.SURFACE and kinds(p) == ["mode_change"]


# -- whatever comes, in whatever order --------------------------------------------------------

# What each frontseat feeds the protocol: ours, setpoints and its own deadlines; DUNE's
# bridge, what DUNE says (a Reference followed, its maneuver ended, a request given up).
BOTH = [
    st.tuples(st.just("depth"), st.sampled_from([0.1, 1.0, 5.8, 6.0, 9.0])),
    st.tuples(st.just("survey_done"), st.none()),
    st.tuples(st.just("setpoint"), st.tuples(st.booleans(), st.booleans())),
    st.tuples(st.just("setpoint"), st.tuples(st.just(True), st.booleans())),
    st.tuples(st.just("request"), st.sampled_from(["", "plan ready"])),
    st.tuples(st.just("request"), st.just("again")),
    st.tuples(st.just("done"), st.sampled_from(["", "all done"])),
    st.tuples(st.just("timer"), st.none()),
]
OPS = {
    "ours": st.one_of(*BOTH, st.tuples(st.just("deadlines"), st.none())),
    "dune": st.one_of(
        *BOTH, st.tuples(st.just("abort"), st.none()),
        st.tuples(st.just("follow"), st.none()), st.tuples(st.just("follow"), st.none()),
        st.tuples(st.just("withdraw"), st.none()),
        st.tuples(st.just("lose"), st.sampled_from(["deadline_missed", "setpoint_timeout"]))),
}
# Where a run begins, by the inputs that take it there: the dive, the handover, the idle
# circle, or the backseat in control.
PRELUDES = {
    "dive": [],
    "handover": [("depth", 6.0), ("survey_done", None)],
    "loiter": [("depth", 6.0), ("survey_done", None), ("lose", "deadline_missed")],
    "backseat": [("depth", 6.0), ("survey_done", None), ("setpoint", (True, False)),
                 ("follow", None)],
}


class Run:
    """The protocol driven by one frontseat's inputs, and what it was told, for the checks."""

    def __init__(self, frontseat: str, t: float) -> None:
        self.p = FrontseatProtocol(SCENARIO)
        self.ours = frontseat == "ours"
        self.t = t
        self.offered = 0
        self.clamped = 0
        self.timer_ran_out = False
        self.armed = False  # a request armed in this LOITER, not withdrawn
        self.events = []

    def setpoint(self, valid: bool, clamped: bool) -> str:
        if self.ours:
            return offer(self.p, self.t, valid, clamped)
        # the bridge sends a setpoint on to DUNE; only DUNE's following it grants control
        screened = self.p.screen(self.t, setpoint(valid))
        return screened if screened != "taken" else self.p.accepted(self.t, clamped)

    def apply(self, op: str, arg) -> None:
        p, t = self.p, self.t
        before = p.mode
        if op == "depth":
            p.on_depth(t, arg)
        elif op == "survey_done" and p.mode in (Mode.DIVE, Mode.SURVEY):
            p.survey_done(t, "evidence", "waiting", north_m=0.0, east_m=0.0, heading_rad=0.0)
        elif op == "abort" and p.mode in (Mode.DIVE, Mode.SURVEY):
            p.abort_survey(t, "aborted")
        elif op == "setpoint":
            self.offered += 1
            self.clamped += self.setpoint(*arg) == "clamped"
        elif op == "follow" and not self.ours:
            p.grant(t, "followed")
        elif op == "request":
            result = p.request_control(t, arg)
            assert (result is ControlRequest.REFUSED) == (
                not p.in_time(t) or p.mode not in (Mode.HANDOVER, Mode.LOITER))
            self.armed |= result is ControlRequest.ARMED
        elif op == "withdraw" and p.control_requested:
            p.withdraw_request(t, "withdrawn")
            self.armed = False
        elif op == "done":
            assert p.mission_done(t, arg) == (before in (Mode.HANDOVER, Mode.BACKSEAT,
                                                         Mode.LOITER))
        elif op == "deadlines":
            p.keep_deadlines(t)
        elif op == "lose":
            if LOSS.get(p.mode) == arg:
                p.lose_control(t, arg, "lost")
            else:
                with pytest.raises(ValueError):
                    p.lose_control(t, arg, "lost")
        elif op == "timer":
            self.timer_ran_out |= p.mission_timer(t) or not p.in_time(t)
        self.check(before, op)

    def check(self, before: Mode, op: str) -> None:
        p = self.p
        self.events += p.take_events()
        if p.mode is not before:
            assert p.mode in EDGES[before], f"{before} -> {p.mode}"
            if p.mode is Mode.BACKSEAT:
                # never without a sign of a valid setpoint, in HANDOVER or after a request
                assert op == ("setpoint" if self.ours else "follow")
                assert before is Mode.HANDOVER or (self.armed and p.in_time(self.t))
            self.armed = False  # a request does not outlive its mode
        if self.timer_ran_out:
            assert p.mode in (Mode.SURFACE, Mode.ENDED)  # the mission timer always wins
        assert p.mode is Mode.LOITER or not p.control_requested
        assert bool(p.control_requested) == self.armed


def check_record(run: Run) -> None:
    """The timeline and the events tell one story, and the counts add up."""
    p = run.p
    tl = p.timeline
    assert (tl[0].t, tl[0].mode, tl[0].reason) == (0.0, Mode.DIVE, "mission start")
    changes = [e for e in run.events if e.previous_mode is not None]
    assert len(changes) == len(tl) - 1
    for a, b, ev in zip(tl[:-1], tl[1:], changes, strict=True):
        assert b.t >= a.t and b.mode is not a.mode
        assert (ev.previous_mode, ev.mode, ev.reason, round(ev.t_s, 3)) == (
            a.mode, b.mode, b.reason, b.t)
    assert {e.kind for e in run.events} <= set(get_args(EventKind))
    if Mode.SURFACE in [e.mode for e in tl]:
        after = [e.mode for e in tl][[e.mode for e in tl].index(Mode.SURFACE) + 1:]
        assert after in ([], [Mode.ENDED])  # after SURFACE, only ENDED
    c = p.counts
    assert c.accepted + c.rejected + c.ignored == run.offered
    assert c.clamped == run.clamped <= c.accepted
    status = p.status(run.t)
    assert (status.mode, status.setpoints_accepted, status.setpoints_rejected,
            status.setpoints_clamped) == (p.mode, c.accepted, c.rejected, c.clamped)
    assert (status.handover_deadline_s is not None) == (p.mode is Mode.HANDOVER)


@settings(max_examples=150)
@given(data=st.data(), frontseat=st.sampled_from(sorted(OPS)),
       prelude=st.sampled_from(sorted(PRELUDES)),
       start=st.sampled_from([0.0, 150.0, TIMEOUT - 60.0]))
def test_any_sequence_keeps_the_rules(data, frontseat, prelude, start):
    run = Run(frontseat, start)
    for op, arg in PRELUDES[prelude]:
        run.apply(op, arg)
    steps = data.draw(st.lists(st.tuples(st.floats(0.0, 15.0), OPS[frontseat]),
                                min_size=20, max_size=80))
    for dt, (op, arg) in steps:
        run.t += dt
        run.apply(op, arg)
    check_record(run)
