"""Our simulated frontseat: it flies the programmed survey and the idle circle itself, keeps
the handover deadline and the setpoint timeout, and applies the backseat's setpoints, each
clamped to the envelope. The modes, the grant of control and what they say are the frontseat
protocol's (`sim_frontseat/protocol/modes.py`); this feeds it from the vehicle's own
navigation: it flies its lanes, its circles and its envelope where its estimate says they are,
and commands headings in its estimate's heading frame. Pure logic; the simulation feeds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from schemas.frontseat import Mode
from schemas.nav import Setpoint
from schemas.scenario import Scenario
from sim_frontseat.guidance import circle_heading, crab_angle, leg_heading
from sim_frontseat.protocol.envelope import Command, Envelope, SeabedBelow
from sim_frontseat.protocol.modes import FrontseatProtocol
from sim_frontseat.protocol.survey import Leg
from sim_frontseat.vehicle import HEADING_GAIN, VehicleState

SURFACE_CIRCLE_FRACTION = 0.9  # of the loiter radius: the circle SURFACE climbs in


@dataclass
class Frontseat:
    scenario: Scenario
    legs: list[Leg]
    seabed: SeabedBelow
    protocol: FrontseatProtocol = field(init=False)
    leg: int = 0
    setpoint: Command | None = None
    loiter_center: tuple[float, float] | None = None
    loiter_depth_m: float = 0.0
    hold_heading_rad: float = 0.0  # HANDOVER: straight on, along the last lane
    surface_center: tuple[float, float] | None = None  # of the circle it climbs in

    def __post_init__(self) -> None:
        spec = self.scenario.vehicle
        self.protocol = FrontseatProtocol(self.scenario)
        self.lookahead_m = 2.0 * spec.min_turn_radius
        self.loiter_radius_m = max(self.scenario.frontseat.loiter_radius, spec.min_turn_radius)
        # A circle through where SURFACE began reaches its diameter away: a little inside the
        # loiter circle leaves room for what a current and the turn's lag put the track off it,
        # so the vehicle comes up within the loiter circle's diameter.
        self.surface_radius_m = max(SURFACE_CIRCLE_FRACTION * self.loiter_radius_m,
                                    spec.min_turn_radius)
        self.envelope = Envelope(self.scenario.vehicle, self.seabed)

    def on_setpoint(self, sp: Setpoint, t: float, state: VehicleState) -> str:
        """Take a setpoint; returns 'accepted', 'clamped', 'ignored' or 'rejected'."""
        p = self.protocol
        screened = p.screen(t, sp)
        if screened != "taken":
            return screened
        p.grant(t, "first valid setpoint", handover="first valid setpoint from the backseat")
        cmd = Command(sp.heading_rad % (2 * math.pi), sp.depth_m, sp.surge_mps)
        safe = self.clamp(cmd, state)
        self.setpoint = cmd
        return p.accepted(t, clamped=safe != cmd)

    # -- the control loop ------------------------------------------------------------------

    def control(self, t: float, s: VehicleState,
                velocity_mps: tuple[float, float] | None = None) -> Command:
        """What the vehicle should hold now, from its navigation `s` and the velocity over
        ground it measures (None: not measured); advances modes and deadlines first."""
        p = self.protocol
        p.mission_timer(t)
        if p.keep_deadlines(t):
            self.loiter_center = None  # a new circle, around where it is now
        survey = self.scenario.survey
        speed = self.scenario.vehicle.speed
        if p.mode in (Mode.DIVE, Mode.SURVEY):
            cmd = self._fly_legs(s, survey.depth, speed)
            p.on_depth(t, s.depth_m)
            if self.leg >= len(self.legs):
                self._survey_done(t, s)
                cmd = Command(s.heading_rad, survey.depth, speed)
        elif p.mode is Mode.HANDOVER:
            cmd = Command(self.hold_heading_rad, survey.depth, speed)
        elif p.mode is Mode.BACKSEAT:
            cmd = self.setpoint or Command(s.heading_rad, s.depth_m, speed)
        elif p.mode is Mode.LOITER:
            cmd = self._loiter(s)
        elif p.mode is Mode.SURFACE:
            p.on_depth(t, s.depth_m)
            cmd = (Command(s.heading_rad, 0.0, 0.0) if p.mode is Mode.ENDED
                   else self._surface(s, velocity_mps))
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
        last = self.legs[-1]
        self.hold_heading_rad = math.atan2(last.end[1] - last.start[1], last.end[0] - last.start[0])
        self.protocol.survey_done(t, "last survey lane flown", "waiting for the backseat",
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

    def _surface(self, s: VehicleState, velocity_mps: tuple[float, float] | None) -> Command:
        """Climb in a circle begun where SURFACE began, as LOITER begins its own (a little
        smaller): the vehicle comes up within the loiter circle's diameter of there, where the
        operator looks for it. In a current it steers across it (the velocity over ground
        shows how much), so that it runs round the circle over ground and is not carried away
        while it climbs."""
        r = self.surface_radius_m
        if self.surface_center is None:
            self.surface_center = (s.north_m - r * math.sin(s.heading_rad),
                                   s.east_m + r * math.cos(s.heading_rad))
        course = circle_heading(s.north_m, s.east_m, self.surface_center, r, self.lookahead_m,
                                clockwise=True)
        # The heading loop holds a steady turn only some way behind its command (its rate is
        # proportional to the error): lead it by that much, or the circle drifts outwards.
        ground_mps = math.hypot(*velocity_mps) if velocity_mps else s.surge_mps
        lead = ground_mps / r / HEADING_GAIN
        heading = course + lead - crab_angle(course, s.heading_rad, s.surge_mps, velocity_mps)
        return Command(heading % (2 * math.pi), 0.0, self.scenario.vehicle.speed)

    def clamp(self, cmd: Command, s: VehicleState) -> Command:
        return self.envelope.clamp(cmd, s.north_m, s.east_m)
