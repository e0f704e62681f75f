"""One simulated vehicle, stepped in mission time: world, vehicle, multibeam and frontseat.

Pure: no bus and no clock of its own. Each `step()` advances mission time by a fixed `dt`, so
the same inputs at the same mission times give the same mission at any speed factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from schemas.frontseat import FrontseatEvent, Mode
from schemas.multibeam import MultibeamPing
from schemas.nav import NavState, Setpoint
from schemas.scenario import Scenario
from sim_frontseat.frontseat import Frontseat
from sim_frontseat.multibeam import MultibeamSonar
from sim_frontseat.survey import survey_legs
from sim_frontseat.vehicle import Vehicle, VehicleState
from sim_frontseat.world import World

STEP_S = 0.1  # 10 Hz mission time: the navigation rate
SONAR_MIN_DEPTH_M = 1.0  # the transducers must be under water


@dataclass
class Step:
    nav: NavState
    ping: MultibeamPing | None = None
    events: list[FrontseatEvent] = field(default_factory=list)
    ping_due: bool = False  # a ping belongs to this step (in `ping`, or from `sound()`)


def _in_windows(t: float, windows: list[tuple[float, float]]) -> bool:
    return any(t0 <= t < t1 for t0, t1 in windows)


class Simulation:
    def __init__(self, scenario: Scenario, dt_s: float = STEP_S,
                 current_mps: tuple[float, float] = (0.0, 0.0)) -> None:
        self.scenario = scenario
        self.dt_s = dt_s
        self.world = World(scenario)
        self.legs = survey_legs(scenario)
        first = self.legs[0]
        heading = math.atan2(first.end[1] - first.start[1], first.end[0] - first.start[0])
        start = VehicleState(scenario.start[0], scenario.start[1], 0.0, heading % (2 * math.pi))
        self.vehicle = Vehicle(scenario.vehicle, start, current_mps)
        self.multibeam = MultibeamSonar(scenario.multibeam, self.world, scenario.seed)
        self.frontseat = Frontseat(scenario, self.legs, self.world)
        self.steps = 0
        self.pings = 0
        self._ping_period_s = 1.0 / scenario.multibeam.rate
        self._next_ping_s = 0.0

    @property
    def t(self) -> float:
        return self.steps * self.dt_s  # a count, so mission time never drifts

    @property
    def mode(self) -> Mode:
        return self.frontseat.mode

    def setpoint(self, sp: Setpoint) -> str:
        return self.frontseat.on_setpoint(sp, self.t, self.vehicle.state)

    def nav(self) -> NavState:
        s = self.vehicle.state
        below = float(self.world.depth_below(s.north_m, s.east_m))
        return NavState(
            t_s=self.t, north_m=s.north_m, east_m=s.east_m, depth_m=s.depth_m,
            altitude_m=max(below - s.depth_m, 0.0), heading_rad=s.heading_rad,
            surge_mps=s.surge_mps, depth_rate_mps=s.depth_rate_mps, yaw_rate_rps=s.yaw_rate_rps,
        )

    def step(self, ping: bool = True) -> Step:
        """Advance one `dt`. A ping due now is cast here, or with `ping=False` left to
        `sound()`: the navigation can then go out first, and the backseat answer it while the
        rays are cast."""
        t = self.t
        cmd = self.frontseat.control(t, self.vehicle.state)
        self.vehicle.step(cmd, self.dt_s)
        self.steps += 1
        out = Step(nav=self.nav(), events=self.frontseat.take_events())
        if self.t >= self._next_ping_s - 1e-9:
            self._next_ping_s += self._ping_period_s
            if self._sonar_on():
                self.pings += 1
                out.ping_due = True
                if ping:
                    out.ping = self.sound()
        # The step's ping goes out before its events, so it is still the survey's.
        out.events = [ev.model_copy(update={"pings": self.pings}) if ev.kind == "survey_done"
                      else ev for ev in out.events]
        return out

    def _sonar_on(self) -> bool:
        return (self.mode not in (Mode.SURFACE, Mode.ENDED)
                and self.vehicle.state.depth_m >= SONAR_MIN_DEPTH_M
                and not _in_windows(self.t, self.scenario.survey.sonar_off))

    def sound(self) -> MultibeamPing:
        """The ping of the step just taken (`Step.ping_due`), from where the vehicle is."""
        s = self.vehicle.state
        pts = self.multibeam.ping(s.north_m, s.east_m, s.depth_m, s.heading_rad)
        return MultibeamPing(t_s=self.t, seq=self.pings, north_m=s.north_m, east_m=s.east_m,
                             depth_m=s.depth_m, heading_rad=s.heading_rad,
                             beams=self.scenario.multibeam.beams,
                             soundings=pts.astype(np.float32))
