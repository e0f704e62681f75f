"""Our frontseat's modes (design 4.4), told from what DUNE says it does: its plan engine
(PlanControlState), the backseat maneuver (FollowRefState) and its supervisor (VehicleState).
DUNE decides; this only translates, and records the timeline and events as ours would. Pure:
no IMC, no bus (states come in by name).

DIVE until survey depth, SURVEY while the plan's lanes run, HANDOVER when the plan reaches the
FollowReference maneuver (its timeout is the deadline), BACKSEAT once DUNE goes after our
first Reference, LOITER when DUNE ends that maneuver on its own (its timeout), SURFACE on
mission done or the mission timer, ENDED on the surface.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from schemas.frontseat import FrontseatStatus, Mode
from schemas.scenario import Scenario
from sim_frontseat.mode_log import ModeLog

DEPTH_REACHED_M = 0.5  # DIVE ends this close to the survey depth, as ours does
SURFACED_M = 0.2
FOLLOWING = frozenset({"GOTO", "LOITER", "HOVER", "ELEVATOR"})  # DUNE steers to a Reference
# A request for control whose maneuver DUNE has not begun by then was refused (a plan that
# DUNE would not start): the backseat may ask again.
REQUEST_START_S = 10.0


@dataclass(frozen=True)
class PlanState:
    state: str  # BLOCKED, READY, INITIALIZING, EXECUTING
    plan_id: str
    man_id: str
    outcome: str  # NONE, SUCCESS, FAILURE


@dataclass
class DuneModes(ModeLog):
    scenario: Scenario
    handover_id: str
    survey_end_s: float | None = None
    handover_deadline_s: float | None = None
    requested_at_s: float = 0.0
    maneuver_running: bool = False  # DUNE runs our FollowReference: references count
    refused: str = ""  # DUNE's latest word on why (a VehicleState error, a plan failure)
    plan: PlanState | None = None
    follow: str = ""  # FollowRefState's latest state
    setpoints: dict[str, int] = field(default_factory=lambda: {
        "accepted": 0, "rejected": 0, "clamped": 0})

    # -- what DUNE says ---------------------------------------------------------------------

    def on_depth(self, t: float, depth_m: float) -> None:
        if self.mode is Mode.DIVE and abs(depth_m - self.scenario.survey.depth) < DEPTH_REACHED_M:
            self._enter(Mode.SURVEY, t, "survey depth reached (DUNE's navigation)")
        elif self.mode is Mode.SURFACE and depth_m < SURFACED_M:
            self._enter(Mode.ENDED, t, "on the surface (DUNE's navigation)")

    def on_plan(self, t: float, p: PlanState, north_m: float, east_m: float,
                heading_rad: float) -> None:
        before, self.plan = self.plan, p
        running = p.state == "EXECUTING"
        at_handover = running and p.man_id == self.handover_id
        if at_handover and self.mode in (Mode.DIVE, Mode.SURVEY):
            self._survey_done(t, north_m, east_m, heading_rad)
        if at_handover:
            self.maneuver_running = True
        ended = before is not None and before.state == "EXECUTING" and not running
        if not ended:
            return
        self.maneuver_running = False
        why = f"DUNE's plan {before.plan_id or '?'} ended ({p.outcome.lower()})"
        if self.refused:
            why += f": {self.refused}"
        if self.mode is Mode.HANDOVER:
            self._enter(Mode.LOITER, t, f"{why}; no Reference within the handover deadline "
                        f"({self.scenario.frontseat.handover_deadline:g} s)", "deadline_missed")
        elif self.mode is Mode.BACKSEAT:
            self._enter(Mode.LOITER, t, f"{why}; no Reference for DUNE's timeout "
                        f"({self.scenario.frontseat.handover_deadline:g} s)", "setpoint_timeout")
        elif self.mode is Mode.LOITER and self.control_requested:
            self.control_requested = ""
            self._event("control_refused", t, why)
        elif self.mode in (Mode.DIVE, Mode.SURVEY):
            self._enter(Mode.SURFACE, t, f"{why} before the survey's end", "mode_change")

    def on_follow_ref(self, t: float, state: str) -> None:
        self.follow = state
        if state == "TIMEOUT":
            self.refused = "FollowReference timed out (DUNE: reference source timed out)"
        if state not in FOLLOWING:
            return
        if self.mode is Mode.HANDOVER:
            self._enter(Mode.BACKSEAT, t, "DUNE follows the first Reference", "control_granted")
        elif self.mode is Mode.LOITER and self.control_requested:
            self._enter(Mode.BACKSEAT, t, f"DUNE follows the first Reference after the request "
                        f"({self.control_requested})", "control_granted")

    def on_vehicle(self, op_mode: str, last_error: str) -> None:
        if op_mode == "ERROR" and last_error:
            self.refused = f"DUNE's vehicle in ERROR: {last_error}"

    # -- what the backseat asks ---------------------------------------------------------------

    def steers(self) -> bool:
        """Whether a setpoint now reaches DUNE as a Reference."""
        if not self.maneuver_running:
            return False
        return self.mode in (Mode.HANDOVER, Mode.BACKSEAT) or (
            self.mode is Mode.LOITER and bool(self.control_requested))

    def request_control(self, t: float, reason: str = "") -> bool:
        """True: start FollowReference again (in LOITER) or nothing to do (HANDOVER)."""
        in_time = t < self.scenario.frontseat.mission_timeout
        if self.mode is Mode.HANDOVER and in_time:
            return False
        if self.mode is Mode.LOITER and in_time:
            if self.control_requested:
                return False  # asked already: the maneuver is on its way
            self.control_requested = reason or "control requested"
            self.requested_at_s = t
            self.refused = ""
            self._event("control_requested", t, self.control_requested)
            return True
        self._event("control_refused", t, f"cannot grant control in {self.mode.value}")
        return False

    def mission_done(self, t: float, reason: str = "") -> bool:
        """True: the vehicle is to surface (the bridge ends the maneuver)."""
        if self.mode in (Mode.BACKSEAT, Mode.LOITER, Mode.HANDOVER):
            self._enter(Mode.SURFACE, t, f"backseat mission done: {reason}".rstrip(": "),
                        "mission_done")
            return True
        self._event("control_refused", t, f"mission done refused in {self.mode.value}")
        return False

    def timer(self, t: float) -> bool:
        """True once, when the mission timer runs out: the bridge stops DUNE's plan. Also
        gives up a request for control that DUNE has not acted on."""
        if (self.mode is Mode.LOITER and self.control_requested and not self.maneuver_running
                and t - self.requested_at_s > REQUEST_START_S):
            self.control_requested = ""
            self._event("control_refused", t, f"DUNE did not start the backseat maneuver "
                        f"within {REQUEST_START_S:g} s of the request")
        fs = self.scenario.frontseat
        if self.mode in (Mode.SURFACE, Mode.ENDED) or t < fs.mission_timeout:
            return False
        self._enter(Mode.SURFACE, t, f"mission timer ({fs.mission_timeout:g} s) ran out",
                    "mission_timeout")
        return True

    # -- modes, events, status ----------------------------------------------------------------

    def _survey_done(self, t: float, north_m: float, east_m: float, heading_rad: float) -> None:
        self.survey_end_s = t
        self.handover_deadline_s = t + self.scenario.frontseat.handover_deadline
        self._event("survey_done", t, "DUNE's plan reached the backseat maneuver")
        self._enter(Mode.HANDOVER, t, "survey done; DUNE waits for the first Reference",
                    "handover", deadline_s=self.handover_deadline_s,
                    survey_depth_m=self.scenario.survey.depth,
                    survey_speed_mps=self.scenario.vehicle.speed,
                    north_m=north_m, east_m=east_m, heading_rad=heading_rad)

    def status(self, t: float) -> FrontseatStatus:
        c = self.setpoints
        return FrontseatStatus(
            t_s=t, mode=self.mode, mode_since_s=self.mode_since_s,
            handover_deadline_s=self.handover_deadline_s if self.mode is Mode.HANDOVER else None,
            mission_timeout_s=self.scenario.frontseat.mission_timeout,
            setpoints_accepted=c["accepted"], setpoints_rejected=c["rejected"],
            setpoints_clamped=c["clamped"], control_requested=bool(self.control_requested),
            real_time_factor=1.0)
