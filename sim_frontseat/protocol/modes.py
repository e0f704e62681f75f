"""The frontseat protocol (design 4.4), written once for both frontseats: the modes, their
deadlines, the grant of control, mission done, the setpoint counts, and the timeline and
events every change leaves.

DIVE -> SURVEY -> HANDOVER -> BACKSEAT -> SURFACE -> ENDED, with LOITER when the backseat
misses the handover deadline or falls silent, and SURFACE from any mode when the mission timer
runs out or on the backseat's mission done. Each frontseat calls the transitions from its own
evidence: ours (`sim_frontseat/frontseat.py`) from its physics and its own deadlines
(`keep_deadlines`), DUNE's bridge (`dune_frontseat/modes.py`) from what DUNE says it does
(DUNE keeps the deadlines there, and says when its maneuver ends). Pure: no bus, no clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Literal

from schemas.frontseat import FrontseatEvent, FrontseatStatus, Mode
from schemas.nav import Setpoint
from schemas.scenario import Scenario
from schemas.timeline import TimelineEntry

DEPTH_REACHED_M = 0.5  # DIVE ends this close to the survey depth
SURFACED_M = 0.2  # SURFACE ends this close to the surface
# How the backseat loses control: the kind of event, by the mode it loses it in.
LOSS = {Mode.HANDOVER: "deadline_missed", Mode.BACKSEAT: "setpoint_timeout"}

Loss = Literal["deadline_missed", "setpoint_timeout"]
Screened = Literal["rejected", "ignored", "taken"]


class ControlRequest(Enum):
    """What a request for control came to."""

    REFUSED = "refused"  # not in this mode, or the mission timer ran out: said as an event
    HANDOVER = "handover"  # nothing to arm: the first valid setpoint takes control anyway
    ARMED = "armed"  # armed now: the first valid setpoint after it takes control
    ARMED_ALREADY = "armed_already"  # asked before, and still armed


@dataclass
class Counts:
    accepted: int = 0
    rejected: int = 0  # invalid: refused
    clamped: int = 0  # accepted, but beyond the envelope
    ignored: int = 0  # valid, but the backseat was not in control


@dataclass
class FrontseatProtocol:
    scenario: Scenario
    mode: Mode = Mode.DIVE
    mode_since_s: float = 0.0
    timeline: list[TimelineEntry] = field(
        default_factory=lambda: [TimelineEntry(t=0.0, mode=Mode.DIVE, reason="mission start")])
    control_requested: str = ""  # in LOITER: why the backseat asked for control ("": it has not)
    requested_s: float = 0.0  # when it asked
    counts: Counts = field(default_factory=Counts)
    survey_end_s: float | None = None
    handover_deadline_s: float | None = None
    last_setpoint_s: float | None = None  # of the last setpoint accepted
    _events: list[FrontseatEvent] = field(default_factory=list)

    def in_time(self, t: float) -> bool:
        """Whether the mission timer still allows the backseat control."""
        return t < self.scenario.frontseat.mission_timeout

    # -- what the vehicle does ----------------------------------------------------------------

    def on_depth(self, t: float, depth_m: float, by: str = "") -> None:
        """DIVE ends at the survey depth, SURFACE on the surface; `by`: whose navigation says
        so, when it is not the frontseat's own."""
        source = f" ({by})" if by else ""
        if self.mode is Mode.DIVE and abs(depth_m - self.scenario.survey.depth) < DEPTH_REACHED_M:
            self._enter(Mode.SURVEY, t, f"survey depth reached{source}")
        elif self.mode is Mode.SURFACE and depth_m < SURFACED_M:
            self._enter(Mode.ENDED, t, f"on the surface{source}")

    def survey_done(self, t: float, evidence: str, waiting: str, *, north_m: float,
                    east_m: float, heading_rad: float) -> None:
        """The programmed survey is over (`evidence`: how the frontseat knows): HANDOVER, and
        the handover deadline runs. The handover event says where the vehicle is, exactly:
        the backseat's first path starts there at any speed, not wherever its latest
        navigation happens to say."""
        assert self.mode in (Mode.DIVE, Mode.SURVEY), self.mode
        self.survey_end_s = t
        self.handover_deadline_s = t + self.scenario.frontseat.handover_deadline
        self._event("survey_done", t, evidence)
        self._enter(Mode.HANDOVER, t, f"survey done; {waiting}", "handover",
                    deadline_s=self.handover_deadline_s,
                    survey_depth_m=self.scenario.survey.depth,
                    survey_speed_mps=self.scenario.vehicle.speed,
                    north_m=north_m, east_m=east_m, heading_rad=heading_rad)

    def abort_survey(self, t: float, reason: str) -> None:
        """The programmed survey cannot go on: the vehicle surfaces."""
        assert self.mode in (Mode.DIVE, Mode.SURVEY), self.mode
        self._enter(Mode.SURFACE, t, reason)

    # -- the backseat's setpoints -------------------------------------------------------------

    def takes_setpoints(self, t: float) -> bool:
        """Whether a valid setpoint counts now: the backseat steers, is due to (HANDOVER), or
        asked for control in LOITER while the mission timer allows."""
        return self.mode in (Mode.HANDOVER, Mode.BACKSEAT) or (
            self.mode is Mode.LOITER and bool(self.control_requested) and self.in_time(t))

    def screen(self, t: float, sp: Setpoint) -> Screened:
        """A setpoint as it arrives: 'rejected' (a value not finite), 'ignored' (valid, but
        not taken now) or 'taken'; the first two are counted here."""
        if not all(math.isfinite(v) for v in (sp.heading_rad, sp.depth_m, sp.surge_mps)):
            self.counts.rejected += 1
            return "rejected"
        if not self.takes_setpoints(t):
            self.counts.ignored += 1
            return "ignored"
        return "taken"

    def accepted(self, t: float, clamped: bool) -> Literal["accepted", "clamped"]:
        """A setpoint taken goes to the vehicle (`clamped`: beyond the envelope)."""
        self.last_setpoint_s = t
        self.counts.accepted += 1
        if clamped:
            self.counts.clamped += 1
            return "clamped"
        return "accepted"

    def grant(self, t: float, evidence: str, *, handover: str | None = None) -> bool:
        """The first valid setpoint (`evidence`: the frontseat's sign of one) takes control:
        in HANDOVER (said as `handover`, if given), or in LOITER after a request while the
        mission timer allows. True: control granted now."""
        if self.mode is Mode.HANDOVER:
            self._enter(Mode.BACKSEAT, t, handover or evidence, "control_granted")
        elif self.mode is Mode.LOITER and self.control_requested and self.in_time(t):
            self._enter(Mode.BACKSEAT, t, f"{evidence} after the request "
                        f"({self.control_requested})", "control_granted")
        else:
            return False
        return True

    # -- deadlines ------------------------------------------------------------------------------

    def keep_deadlines(self, t: float) -> bool:
        """The handover deadline and the setpoint timeout, for a frontseat that keeps them
        itself (ours; DUNE keeps its own and says so). True: control lost now."""
        fs = self.scenario.frontseat
        if self.mode is Mode.HANDOVER:
            assert self.handover_deadline_s is not None
            if t > self.handover_deadline_s:
                self.lose_control(t, "deadline_missed", f"no valid setpoint within the handover "
                                  f"deadline ({fs.handover_deadline:g} s)")
                return True
        elif self.mode is Mode.BACKSEAT:
            assert self.last_setpoint_s is not None
            if t - self.last_setpoint_s > fs.setpoint_timeout:
                self.lose_control(t, "setpoint_timeout",
                                  f"no setpoint for {fs.setpoint_timeout:g} s")
                return True
        return False

    def lose_control(self, t: float, kind: Loss, reason: str) -> None:
        """The backseat loses control to the idle circle: the handover deadline passed without
        a valid setpoint (`deadline_missed`, from HANDOVER), or its setpoints stopped
        (`setpoint_timeout`, from BACKSEAT)."""
        if LOSS.get(self.mode) != kind:
            raise ValueError(f"{kind} cannot happen in {self.mode.value}")
        self._enter(Mode.LOITER, t, reason, kind)

    def mission_timer(self, t: float) -> bool:
        """Once the mission timer has run out, any mode surfaces. True: it did, now."""
        fs = self.scenario.frontseat
        if self.mode in (Mode.SURFACE, Mode.ENDED) or self.in_time(t):
            return False
        self._enter(Mode.SURFACE, t, f"mission timer ({fs.mission_timeout:g} s) ran out",
                    "mission_timeout")
        return True

    # -- the backseat's commands ----------------------------------------------------------------

    def request_control(self, t: float, reason: str = "") -> ControlRequest:
        """A request arms the grant (in LOITER); only a valid setpoint after it takes control,
        so a backseat that asks while its setpoints cannot follow (a stopped follower) never
        gets control only to lose it a timeout later."""
        if self.mode is Mode.HANDOVER and self.in_time(t):
            return ControlRequest.HANDOVER
        if self.mode is Mode.LOITER and self.in_time(t):
            if self.control_requested:
                return ControlRequest.ARMED_ALREADY
            self.control_requested = reason or "control requested"
            self.requested_s = t
            self._event("control_requested", t, self.control_requested)
            return ControlRequest.ARMED
        self._event("control_refused", t, f"cannot grant control in {self.mode.value}")
        return ControlRequest.REFUSED

    def withdraw_request(self, t: float, reason: str) -> None:
        """A request that cannot be met after all (the frontseat says why): the backseat may
        ask again."""
        assert self.control_requested
        self.control_requested = ""
        self._event("control_refused", t, reason)

    def mission_done(self, t: float, reason: str = "") -> bool:
        """The backseat's mission is over: the vehicle surfaces, if the backseat had its turn
        (HANDOVER, BACKSEAT, LOITER). True: it does."""
        if self.mode in (Mode.BACKSEAT, Mode.LOITER, Mode.HANDOVER):
            self._enter(Mode.SURFACE, t, f"backseat mission done: {reason}".rstrip(": "),
                        "mission_done")
            return True
        self._event("control_refused", t, f"mission done refused in {self.mode.value}")
        return False

    # -- what it says -----------------------------------------------------------------------------

    def status(self, t: float) -> FrontseatStatus:
        c = self.counts
        return FrontseatStatus(
            t_s=t, mode=self.mode, mode_since_s=self.mode_since_s,
            handover_deadline_s=self.handover_deadline_s if self.mode is Mode.HANDOVER else None,
            mission_timeout_s=self.scenario.frontseat.mission_timeout,
            setpoints_accepted=c.accepted, setpoints_rejected=c.rejected,
            setpoints_clamped=c.clamped, control_requested=bool(self.control_requested),
        )

    def take_events(self) -> list[FrontseatEvent]:
        """The events since the last call, oldest first."""
        events, self._events = self._events, []
        return events

    def _enter(self, mode: Mode, t: float, reason: str, kind: str = "mode_change",
               **extra: float) -> None:
        """Change mode (a request for control does not outlive the mode it was made in)."""
        previous = self.mode
        if mode is previous:
            return
        self.mode, self.mode_since_s = mode, t
        self.control_requested = ""
        self.timeline.append(TimelineEntry(t=round(t, 3), mode=mode, reason=reason))
        self._events.append(FrontseatEvent(t_s=t, kind=kind, mode=mode, previous_mode=previous,
                                           reason=reason, **extra))

    def _event(self, kind: str, t: float, reason: str) -> None:
        self._events.append(FrontseatEvent(t_s=t, kind=kind, mode=self.mode, reason=reason))
