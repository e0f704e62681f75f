"""Our frontseat's modes (design 4.4), told from what DUNE says it does: its plan engine
(PlanControlState), the backseat maneuver (FollowRefState) and its supervisor (VehicleState).
DUNE decides; this only translates, into the transitions of the frontseat protocol that ours
also follows (`sim_frontseat/protocol/modes.py`), which keeps the timeline and the events.
Pure: no IMC, no bus (states come in by name).

DIVE until survey depth, SURVEY while the plan's lanes run, HANDOVER when the plan reaches the
FollowReference maneuver (its timeout is the deadline), BACKSEAT once DUNE goes after our
first Reference, LOITER when DUNE ends that maneuver on its own (its timeout), SURFACE on
mission done or the mission timer, ENDED on the surface.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from schemas.frontseat import Mode
from schemas.scenario import Scenario
from sim_frontseat.protocol.modes import ControlRequest, FrontseatProtocol

FOLLOWING = frozenset({"GOTO", "LOITER", "HOVER", "ELEVATOR"})  # DUNE steers to a Reference
# A request for control whose maneuver DUNE has not begun by then was refused (a plan that
# DUNE would not start): the backseat may ask again.
REQUEST_START_MISSION_S = 10.0


@dataclass(frozen=True)
class PlanState:
    state: str  # BLOCKED, READY, INITIALIZING, EXECUTING
    plan_id: str
    man_id: str
    outcome: str  # NONE, SUCCESS, FAILURE


@dataclass
class DuneModes:
    scenario: Scenario
    handover_id: str
    protocol: FrontseatProtocol = field(init=False)
    maneuver_running: bool = False  # DUNE runs our FollowReference: references count
    refused: str = ""  # DUNE's latest word on why (a VehicleState error, a plan failure)
    plan: PlanState | None = None
    follow: str = ""  # FollowRefState's latest state

    def __post_init__(self) -> None:
        self.protocol = FrontseatProtocol(self.scenario)

    # -- what DUNE says ---------------------------------------------------------------------

    def on_depth(self, t: float, depth_m: float) -> None:
        self.protocol.on_depth(t, depth_m, by="DUNE's navigation")

    def on_plan(self, t: float, p: PlanState, north_m: float, east_m: float,
                heading_rad: float) -> None:
        before, self.plan = self.plan, p
        protocol = self.protocol
        running = p.state == "EXECUTING"
        at_handover = running and p.man_id == self.handover_id
        if at_handover and protocol.mode in (Mode.DIVE, Mode.SURVEY):
            protocol.survey_done(t, "DUNE's plan reached the backseat maneuver",
                                 "DUNE waits for the first Reference",
                                 north_m=north_m, east_m=east_m, heading_rad=heading_rad)
        if at_handover:
            self.maneuver_running = True
        ended = before is not None and before.state == "EXECUTING" and not running
        if ended:
            self.maneuver_running = False
            self._plan_ended(t, before, p)

    def _plan_ended(self, t: float, before: PlanState, p: PlanState) -> None:
        """DUNE's plan is over, by its own decision: the backseat's maneuver timed out, or the
        survey could not go on."""
        protocol = self.protocol
        why = f"DUNE's plan {before.plan_id or '?'} ended ({p.outcome.lower()})"
        if self.refused:
            why += f": {self.refused}"
        timeout = self.scenario.frontseat.handover_deadline  # FollowReference's own
        if protocol.mode is Mode.HANDOVER:
            protocol.lose_control(t, "deadline_missed", f"{why}; no Reference within the "
                                  f"handover deadline ({timeout:g} s)")
        elif protocol.mode is Mode.BACKSEAT:
            protocol.lose_control(t, "setpoint_timeout", f"{why}; no Reference for DUNE's "
                                  f"timeout ({timeout:g} s)")
        elif protocol.mode is Mode.LOITER and protocol.control_requested:
            protocol.withdraw_request(t, why)
        elif protocol.mode in (Mode.DIVE, Mode.SURVEY):
            protocol.abort_survey(t, f"{why} before the survey's end")

    def on_follow_ref(self, t: float, state: str) -> None:
        self.follow = state
        if state == "TIMEOUT":
            self.refused = "FollowReference timed out (DUNE: reference source timed out)"
        if state in FOLLOWING:
            self.protocol.grant(t, "DUNE follows the first Reference")

    def on_vehicle(self, op_mode: str, last_error: str) -> None:
        if op_mode == "ERROR" and last_error:
            self.refused = f"DUNE's vehicle in ERROR: {last_error}"

    # -- what the backseat asks ---------------------------------------------------------------

    def steers(self, t: float) -> bool:
        """Whether a setpoint now reaches DUNE as a Reference."""
        return self.maneuver_running and self.protocol.takes_setpoints(t)

    def request_control(self, t: float, reason: str = "") -> bool:
        """True: start FollowReference again (in LOITER). In HANDOVER there is nothing to do,
        and a request already armed has its maneuver on the way."""
        if self.protocol.request_control(t, reason) is not ControlRequest.ARMED:
            return False
        self.refused = ""
        return True

    def timer(self, t: float) -> bool:
        """True once, when the mission timer runs out: the bridge stops DUNE's plan. Also
        gives up a request for control that DUNE has not acted on."""
        protocol = self.protocol
        if (protocol.mode is Mode.LOITER and protocol.control_requested
                and not self.maneuver_running
                and t - protocol.requested_s > REQUEST_START_MISSION_S):
            protocol.withdraw_request(t, f"DUNE did not start the backseat maneuver within "
                                      f"{REQUEST_START_MISSION_S:g} s of the request")
        return protocol.mission_timer(t)
