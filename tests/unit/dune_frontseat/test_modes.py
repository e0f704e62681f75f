"""Our modes told from what DUNE says: its plan engine, its FollowReference maneuver and its
supervisor, in the orders DUNE says them (no DUNE here: states come in by name)."""

from __future__ import annotations

from hypothesis import example, given
from hypothesis import strategies as st

from dune_frontseat.modes import DuneModes, PlanState
from dune_frontseat.survey_plan import HANDOVER_ID
from schemas.frontseat import Mode
from schemas.scenario import Scenario

SCENARIO = Scenario.model_validate({"survey": {"depth": 4.0},
                                    "frontseat": {"handover_deadline": 10.0,
                                                  "mission_timeout": 900.0}})


def running(man_id: str, plan_id: str = "auv-survey") -> PlanState:
    return PlanState("EXECUTING", plan_id, man_id, "NONE")


def ended(outcome: str, plan_id: str = "auv-survey") -> PlanState:
    return PlanState("READY", plan_id, "", outcome)


def at_handover(t: float = 200.0) -> DuneModes:
    m = DuneModes(SCENARIO, HANDOVER_ID)
    m.on_plan(1.0, running("dive"), 0.0, 0.0, 0.0)
    m.on_depth(30.0, 3.8)
    m.on_plan(31.0, running("lane0.0"), 0.0, 0.0, 0.0)
    m.on_plan(t, running(HANDOVER_ID), 60.0, 5.0, 0.2)
    m.on_follow_ref(t, "WAIT")
    return m


def kinds(m: DuneModes) -> list[str]:
    return [e.kind for e in m.protocol.take_events()]


def test_the_survey_then_the_handover_with_the_deadline_dune_enforces():
    m = at_handover(200.0)
    assert [e.mode for e in m.protocol.timeline] == [Mode.DIVE, Mode.SURVEY, Mode.HANDOVER]
    evs = m.protocol.take_events()
    handover = next(e for e in evs if e.kind == "handover")
    assert handover.deadline_s == 210.0 and (handover.north_m, handover.east_m) == (60.0, 5.0)
    assert [e.kind for e in evs].index("survey_done") < [e.kind for e in evs].index("handover")
    assert m.steers(200.0)  # the maneuver waits: references count from now


def test_the_first_reference_followed_gives_control_and_dunes_timeout_takes_it_back():
    m = at_handover()
    m.protocol.take_events()
    m.on_follow_ref(201.0, "GOTO")
    assert m.protocol.mode is Mode.BACKSEAT and kinds(m) == ["control_granted"]
    m.on_follow_ref(240.0, "TIMEOUT")
    m.on_plan(240.1, ended("FAILURE"), 0.0, 0.0, 0.0)
    assert m.protocol.mode is Mode.LOITER and not m.steers(240.1)
    (ev,) = m.protocol.take_events()
    assert ev.kind == "setpoint_timeout" and "timed out" in ev.reason
    # Asked again: the maneuver restarts, and the first reference it follows gives control.
    assert m.request_control(250.0, "plan ready")
    assert not m.request_control(250.5, "again")  # once is enough
    assert not m.steers(250.5)  # until DUNE runs the new maneuver
    m.on_plan(251.0, running(HANDOVER_ID, "auv-backseat"), 0.0, 0.0, 0.0)
    assert m.steers(251.0) and m.protocol.mode is Mode.LOITER
    m.on_follow_ref(251.2, "WAIT")
    m.on_follow_ref(252.0, "GOTO")
    assert m.protocol.mode is Mode.BACKSEAT
    assert kinds(m) == ["control_requested", "control_granted"]


def test_no_reference_at_all_is_a_missed_deadline():
    m = at_handover(200.0)
    m.protocol.take_events()
    m.on_follow_ref(210.0, "TIMEOUT")
    m.on_plan(210.1, ended("FAILURE"), 0.0, 0.0, 0.0)
    assert m.protocol.mode is Mode.LOITER and kinds(m) == ["deadline_missed"]


def test_mission_done_surfaces_and_the_surface_ends_it():
    m = at_handover()
    m.on_follow_ref(201.0, "GOTO")
    assert m.protocol.mission_done(400.0, "all done")
    assert m.protocol.mode is Mode.SURFACE
    m.on_plan(400.2, ended("SUCCESS"), 0.0, 0.0, 0.0)  # MANDONE: the plan ends well
    assert m.protocol.mode is Mode.SURFACE
    m.on_depth(420.0, 1.0)
    assert m.protocol.mode is Mode.SURFACE
    m.on_depth(430.0, 0.1)
    assert m.protocol.mode is Mode.ENDED
    assert [e.mode for e in m.protocol.timeline][-2:] == [Mode.SURFACE, Mode.ENDED]


def test_a_plan_that_fails_during_the_survey_surfaces_and_says_dunes_reason():
    m = DuneModes(SCENARIO, HANDOVER_ID)
    m.on_plan(1.0, running("dive"), 0.0, 0.0, 0.0)
    m.on_vehicle("ERROR", "Depth Sensor: no data")
    m.on_plan(20.0, ended("FAILURE"), 0.0, 0.0, 0.0)
    assert m.protocol.mode is Mode.SURFACE and "Depth Sensor" in m.protocol.timeline[-1].reason
    assert not m.protocol.mission_done(21.0)  # nothing to end: refused, and said
    assert kinds(m)[-1] == "control_refused"


@given(t=st.floats(0.0, 2000.0))
@example(t=SCENARIO.frontseat.mission_timeout - 0.5)  # the second call is the one that fires
def test_the_mission_timer_surfaces_once_whatever_the_mode(t):
    m = at_handover()
    timeout = SCENARIO.frontseat.mission_timeout
    first = m.timer(t)
    assert first == (t >= timeout)
    assert m.protocol.mode is (Mode.SURFACE if first else Mode.HANDOVER)
    second = m.timer(t + 1.0)
    assert second == (t < timeout <= t + 1.0)  # once only
    assert m.protocol.mode is (Mode.SURFACE if first or second else Mode.HANDOVER)


@given(states=st.lists(st.sampled_from(["WAIT", "GOTO", "LOITER", "HOVER", "ELEVATOR",
                                        "TIMEOUT"]), max_size=12))
def test_follow_ref_states_alone_never_give_control_outside_the_handover(states):
    """Before the plan reaches the backseat maneuver, whatever DUNE's maneuver says (a stale
    state from an earlier plan), the backseat does not steer."""
    m = DuneModes(SCENARIO, HANDOVER_ID)
    m.on_plan(1.0, running("dive"), 0.0, 0.0, 0.0)
    for k, s in enumerate(states):
        m.on_follow_ref(2.0 + k, s)
    assert m.protocol.mode is Mode.DIVE and not m.steers(2.0 + len(states))


def test_a_request_dune_never_acts_on_is_given_up_so_the_backseat_may_ask_again():
    m = at_handover()
    m.on_follow_ref(201.0, "GOTO")
    m.on_follow_ref(240.0, "TIMEOUT")
    m.on_plan(240.1, ended("FAILURE"), 0.0, 0.0, 0.0)
    m.protocol.take_events()
    assert m.request_control(250.0, "plan ready")
    m.timer(255.0)
    assert m.protocol.control_requested and kinds(m) == ["control_requested"]
    m.timer(261.0)  # DUNE never ran the maneuver asked for
    assert not m.protocol.control_requested and kinds(m) == ["control_refused"]
    assert m.request_control(262.0, "again")  # asked again: the maneuver is started again
