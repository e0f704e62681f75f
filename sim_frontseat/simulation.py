"""One simulated vehicle, stepped in mission time: vehicle, navigation, frontseat and payload
(the world seen by the multibeam and the altimeter). The vehicle moves in truth, in the ocean's
current; the frontseat, the bus and the soundings' placing have only the navigation's estimate.

Pure: no bus and no clock of its own. Each `step()` advances mission time by a fixed `dt`, so
the same inputs at the same mission times give the same mission at any speed factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from schemas.frontseat import FrontseatEvent, Mode
from schemas.multibeam import MultibeamPing
from schemas.nav import NavState, Setpoint
from schemas.scenario import Scenario
from sim_frontseat.frontseat import Frontseat
from sim_frontseat.navigation import DeadReckoning, Estimate
from sim_frontseat.payload.payload import Payload
from sim_frontseat.protocol.survey import survey_legs
from sim_frontseat.vehicle import Vehicle, VehicleState

STEP_MISSION_S = 0.1  # 10 Hz: the navigation rate


@dataclass
class SimStep:
    nav: NavState  # the estimate: what the backseat hears
    truth: VehicleState | None = None  # where the vehicle really is
    ping: MultibeamPing | None = None
    events: list[FrontseatEvent] = field(default_factory=list)
    ping_due: bool = False  # a ping belongs to this step (in `ping`, or from `sound()`)


class Simulation:
    def __init__(self, scenario: Scenario, dt_s: float = STEP_MISSION_S) -> None:
        self.scenario = scenario
        self.dt_s = dt_s
        self.payload = Payload(scenario)
        self.world = self.payload.world
        self.legs = survey_legs(scenario)
        first = self.legs[0]
        heading = math.atan2(first.end[1] - first.start[1], first.end[0] - first.start[0])
        start = VehicleState(scenario.start[0], scenario.start[1], 0.0, heading % (2 * math.pi))
        self.vehicle = Vehicle(scenario.vehicle, start, scenario.ocean)
        self.navigation = DeadReckoning(scenario.navigation, scenario.seed, start,
                                        self.vehicle.ground_velocity_mps(0.0))
        self.frontseat = Frontseat(scenario, self.legs, self.world)
        self.steps = 0

    @property
    def t(self) -> float:
        return self.steps * self.dt_s  # a count, so mission time never drifts

    @property
    def pings(self) -> int:
        return self.payload.pings

    @property
    def mode(self) -> Mode:
        return self.frontseat.protocol.mode

    @property
    def estimate(self) -> Estimate:
        return self.navigation.estimate

    def setpoint(self, sp: Setpoint) -> str:
        return self.frontseat.on_setpoint(sp, self.t, self.estimate.state)

    def nav(self) -> NavState:
        """The navigation as the vehicle states it: its estimate, with depth and altitude true
        (pressure and the DVL's range measure them, whatever the position's error)."""
        est = self.estimate
        s, truth = est.state, self.vehicle.state
        return NavState(
            t_s=self.t, north_m=s.north_m, east_m=s.east_m, depth_m=s.depth_m,
            altitude_m=self.payload.altitude_m(truth.north_m, truth.east_m, truth.depth_m),
            heading_rad=s.heading_rad,
            surge_mps=s.surge_mps, depth_rate_mps=s.depth_rate_mps, yaw_rate_rps=s.yaw_rate_rps,
            velocity_north_mps=est.velocity_north_mps, velocity_east_mps=est.velocity_east_mps,
            position_sigma_m=est.sigma_m,
        )

    def truth_nav(self) -> NavState:
        """The same fix from the truth: where the vehicle really is, for the flight record."""
        s = self.vehicle.state
        vn, ve = self.vehicle.ground_velocity_mps(self.t)
        return NavState(
            t_s=self.t, north_m=s.north_m, east_m=s.east_m, depth_m=s.depth_m,
            altitude_m=self.payload.altitude_m(s.north_m, s.east_m, s.depth_m),
            heading_rad=s.heading_rad,
            surge_mps=s.surge_mps, depth_rate_mps=s.depth_rate_mps, yaw_rate_rps=s.yaw_rate_rps,
            velocity_north_mps=vn, velocity_east_mps=ve, position_sigma_m=0.0,
        )

    def step(self, ping: bool = True) -> SimStep:
        """Advance one `dt`. A ping due now is cast here, or with `ping=False` left to
        `sound()`: the navigation can then go out first, and the backseat answer it while the
        rays are cast."""
        t = self.t
        est = self.estimate
        # The frontseat flies by its navigation, in its heading frame; the vehicle's heading
        # loop holds that command in truth.
        cmd = self.frontseat.control(t, est.state,
                                     (est.velocity_north_mps, est.velocity_east_mps))
        before = self.vehicle.state
        self.vehicle.step(self.navigation.true_command(cmd), self.dt_s, t)
        self.steps += 1
        self.navigation.step(before, self.vehicle.state,
                             self.vehicle.ground_velocity_mps(self.t), self.dt_s)
        out = SimStep(nav=self.nav(), truth=self.vehicle.state,
                      events=self.frontseat.protocol.take_events())
        running = self.mode not in (Mode.SURFACE, Mode.ENDED)
        if self.payload.due(self.t, out.nav.depth_m, running):
            out.ping_due = True
            if ping:
                out.ping = self.sound()
        # The step's ping goes out before its events, so it is still the survey's.
        out.events = [ev.model_copy(update={"pings": self.pings}) if ev.kind == "survey_done"
                      else ev for ev in out.events]
        return out

    def sound(self) -> MultibeamPing:
        """The ping of the step just taken (`SimStep.ping_due`): cast from where the vehicle
        is, its soundings placed from where it believes it is."""
        s, est = self.vehicle.state, self.estimate
        return self.payload.sound(self.t, s.north_m, s.east_m, s.depth_m, s.heading_rad,
                                  placed=(est.state.north_m, est.state.east_m,
                                          est.state.heading_rad),
                                  position_sigma_m=est.sigma_m)
