"""The frontseat: its modes, its deadlines, and what it lets the backseat ask for.

DIVE -> SURVEY -> HANDOVER -> BACKSEAT -> SURFACE -> ENDED, with LOITER (the idle circle)
when the backseat misses the handover deadline or falls silent for `setpoint_timeout`, and
SURFACE from anywhere when the mission timer runs out (design 4.4). Setpoints are applied only
in BACKSEAT, each clamped to the envelope: never deeper than max_depth, never closer to the
seabed than min_altitude (looking ahead by what the vehicle can climb), never faster than the
vehicle's speed. Pure logic; the simulation and the service feed it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from schemas.frontseat import FrontseatStatus, Mode
from schemas.nav import Setpoint
from schemas.scenario import Scenario
from sim_frontseat.envelope import Envelope
from sim_frontseat.guidance import circle_heading, leg_heading
from sim_frontseat.mode_log import ModeLog
from sim_frontseat.survey import Leg
from sim_frontseat.vehicle import Command, VehicleState
from sim_frontseat.world import World

DEPTH_REACHED_M = 0.5  # DIVE ends this close to the survey depth
SURFACED_M = 0.2  # SURFACE ends this close to the surface


@dataclass
class Counts:
    accepted: int = 0
    rejected: int = 0  # invalid: refused
    clamped: int = 0  # accepted, but beyond the envelope
    ignored: int = 0  # valid, but the backseat was not in control


@dataclass
class Frontseat(ModeLog):
    scenario: Scenario
    legs: list[Leg]
    world: World
    leg: int = 0
    counts: Counts = field(default_factory=Counts)
    survey_end_s: float | None = None
    handover_deadline_s: float | None = None
    first_setpoint_s: float | None = None
    last_setpoint_s: float | None = None
    setpoint: Command | None = None
    loiter_center: tuple[float, float] | None = None
    loiter_depth_m: float = 0.0
    hold_heading_rad: float = 0.0  # HANDOVER: straight on, along the last lane

    def __post_init__(self) -> None:
        spec = self.scenario.vehicle
        self.lookahead_m = 2.0 * spec.min_turn_radius
        self.loiter_radius_m = max(self.scenario.frontseat.loiter_radius, spec.min_turn_radius)
        self.envelope = Envelope(self.scenario.vehicle, self.world)

    # -- inputs from the backseat ----------------------------------------------------------

    def on_setpoint(self, sp: Setpoint, t: float, state: VehicleState) -> str:
        """Take a setpoint; returns 'accepted', 'clamped', 'ignored' or 'rejected'."""
        values = (sp.heading_rad, sp.depth_m, sp.surge_mps)
        if not all(math.isfinite(v) for v in values):
            self.counts.rejected += 1
            return "rejected"
        if self.mode is Mode.HANDOVER:
            self.first_setpoint_s = t
            self._enter(Mode.BACKSEAT, t, "first valid setpoint from the backseat",
                        "control_granted")
        elif self.mode is Mode.LOITER and self.control_requested \
                and t < self.scenario.frontseat.mission_timeout:
            self._enter(Mode.BACKSEAT, t, f"first valid setpoint after the request "
                        f"({self.control_requested})", "control_granted")
        elif self.mode is not Mode.BACKSEAT:
            self.counts.ignored += 1
            return "ignored"
        cmd = Command(sp.heading_rad % (2 * math.pi), sp.depth_m, sp.surge_mps)
        safe = self.clamp(cmd, state)
        self.setpoint = cmd
        self.last_setpoint_s = t
        self.counts.accepted += 1
        if safe != cmd:
            self.counts.clamped += 1
            return "clamped"
        return "accepted"

    def on_request_control(self, t: float, reason: str = "") -> bool:
        """A request arms the grant; only a valid setpoint after it takes control. A backseat
        that asks while its setpoints cannot follow (a stopped follower) so never gets
        control only to lose it a timeout later."""
        in_time = t < self.scenario.frontseat.mission_timeout
        if self.mode is Mode.HANDOVER and in_time:
            return True  # its first valid setpoint takes control anyway
        if self.mode is Mode.LOITER and in_time:
            if not self.control_requested:
                self.control_requested = reason or "control requested"
                self._event("control_requested", t, self.control_requested)
            return True
        self._event("control_refused", t, f"cannot grant control in {self.mode.value}")
        return False

    def on_mission_done(self, t: float, reason: str = "") -> bool:
        if self.mode in (Mode.BACKSEAT, Mode.LOITER, Mode.HANDOVER):
            self._enter(Mode.SURFACE, t, f"backseat mission done: {reason}".rstrip(": "),
                        "mission_done")
            return True
        self._event("control_refused", t, f"mission done refused in {self.mode.value}")
        return False

    # -- the control loop ------------------------------------------------------------------

    def control(self, t: float, s: VehicleState) -> Command:
        """What the vehicle should hold now; advances modes and deadlines first."""
        fs = self.scenario.frontseat
        if self.mode not in (Mode.SURFACE, Mode.ENDED) and t >= fs.mission_timeout:
            self._enter(Mode.SURFACE, t, f"mission timer ({fs.mission_timeout:g} s) ran out",
                        "mission_timeout")
        survey = self.scenario.survey
        speed = self.scenario.vehicle.speed
        if self.mode in (Mode.DIVE, Mode.SURVEY):
            cmd = self._fly_legs(s, survey.depth, speed)
            if self.mode is Mode.DIVE and abs(s.depth_m - survey.depth) < DEPTH_REACHED_M:
                self._enter(Mode.SURVEY, t, "survey depth reached")
            if self.leg >= len(self.legs):
                self._survey_done(t, s)
                cmd = Command(s.heading_rad, survey.depth, speed)
        elif self.mode is Mode.HANDOVER:
            cmd = Command(self.hold_heading_rad, survey.depth, speed)
            assert self.handover_deadline_s is not None
            if t > self.handover_deadline_s:
                self._enter(Mode.LOITER, t, f"no valid setpoint within the handover deadline "
                            f"({fs.handover_deadline:g} s)", "deadline_missed")
                cmd = self._loiter(s)
        elif self.mode is Mode.BACKSEAT:
            assert self.last_setpoint_s is not None
            if t - self.last_setpoint_s > fs.setpoint_timeout:
                self._enter(Mode.LOITER, t, f"no setpoint for {fs.setpoint_timeout:g} s",
                            "setpoint_timeout")
                cmd = self._loiter(s)
            else:
                cmd = self.setpoint or Command(s.heading_rad, s.depth_m, speed)
        elif self.mode is Mode.LOITER:
            cmd = self._loiter(s)
        elif self.mode is Mode.SURFACE:
            if s.depth_m < SURFACED_M:
                self._enter(Mode.ENDED, t, "on the surface")
                cmd = Command(s.heading_rad, 0.0, 0.0)
            else:
                cmd = Command(s.heading_rad, 0.0, speed)
        else:
            cmd = Command(s.heading_rad, 0.0, 0.0)
        return self.clamp(cmd, s)

    def _fly_legs(self, s: VehicleState, depth_m: float, speed: float) -> Command:
        heading = s.heading_rad
        while self.leg < len(self.legs):
            leg = self.legs[self.leg]
            heading, left = leg_heading(s.north_m, s.east_m, leg.start, leg.end, self.lookahead_m)
            if left > 0:
                break
            self.leg += 1
        return Command(heading, depth_m, speed)

    def _survey_done(self, t: float, s: VehicleState) -> None:
        fs = self.scenario.frontseat
        self.survey_end_s = t
        self.handover_deadline_s = t + fs.handover_deadline
        last = self.legs[-1]
        self.hold_heading_rad = math.atan2(last.end[1] - last.start[1], last.end[0] - last.start[0])
        self._event("survey_done", t, "last survey lane flown")
        self._enter(Mode.HANDOVER, t, "survey done; waiting for the backseat", "handover",
                    deadline_s=self.handover_deadline_s,
                    survey_depth_m=self.scenario.survey.depth,
                    survey_speed_mps=self.scenario.vehicle.speed,
                    # where it is, exactly: the backseat's first path starts here at any
                    # speed, not wherever its latest navigation happens to say
                    north_m=s.north_m, east_m=s.east_m, heading_rad=s.heading_rad)

    def _loiter(self, s: VehicleState) -> Command:
        if self.loiter_center is None:
            # Start the circle where the vehicle is, at its depth: the centre lies to starboard.
            r = self.loiter_radius_m
            self.loiter_depth_m = s.depth_m
            self.loiter_center = (s.north_m - r * math.sin(s.heading_rad),
                                  s.east_m + r * math.cos(s.heading_rad))
        heading = circle_heading(s.north_m, s.east_m, self.loiter_center, self.loiter_radius_m,
                                 self.lookahead_m, clockwise=True)
        return Command(heading, self.loiter_depth_m, self.scenario.vehicle.speed)

    def clamp(self, cmd: Command, s: VehicleState) -> Command:
        return self.envelope.clamp(cmd, s)

    # -- modes, events, status -------------------------------------------------------------

    def _entered(self, mode: Mode) -> None:
        if mode is Mode.LOITER:  # a new circle, around where it is now
            self.loiter_center = None

    def status(self, t: float) -> FrontseatStatus:
        c = self.counts
        return FrontseatStatus(
            t_s=t, mode=self.mode, mode_since_s=self.mode_since_s,
            handover_deadline_s=self.handover_deadline_s if self.mode is Mode.HANDOVER else None,
            mission_timeout_s=self.scenario.frontseat.mission_timeout,
            setpoints_accepted=c.accepted, setpoints_rejected=c.rejected,
            setpoints_clamped=c.clamped, control_requested=bool(self.control_requested),
        )
