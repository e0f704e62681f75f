"""The simulated frontseat as a service: it owns the mission clock and flies the vehicle.

It steps the simulation at a fixed mission-time step, paced to at most `speed` times real
time, and publishes the clock, navigation (10 Hz mission time), status, events and multibeam
pings; it takes setpoints and commands from the backseat. Two things hold the pace back, so
that a busy host never costs the vehicle what the water would not: lockstep with the
backseat's control loop (`lockstep.py`), and real time (times `compute_factor`) while a
service computes a plan or a detection. When the vehicle is back on the surface it writes
the timeline (design 4.4) and the service ends.
"""

from __future__ import annotations

import asyncio
import math
import time
from typing import Any

from pydantic import Field

from runtime.clock import SPEED_MAX, MasterClock
from runtime.compute import ComputeWatch
from runtime.crew import wait_for_crew
from runtime.service import Service
from runtime.tasks import run_with_daemons
from schemas.compute import ComputeState
from schemas.frontseat import Mode
from schemas.mission import MissionSetup
from schemas.nav import Setpoint
from schemas.topics import (
    CLOCK,
    COMPUTE,
    FRONTSEAT_COMMAND,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    MULTIBEAM,
    NAV,
    SETPOINT,
    SURVEY_PLAN,
)
from sim_frontseat.inputs import BackseatInputs
from sim_frontseat.lockstep import Lockstep
from sim_frontseat.pacing import UNMEASURED_PACE_MAX, TickPacer
from sim_frontseat.protocol.params import VehicleRecordParams
from sim_frontseat.protocol.record import RECORD_EVERY_WALL_S, FlightRecord, write_timeline
from sim_frontseat.protocol.survey import survey_plan
from sim_frontseat.protocol.ticks import FLUSH_WALL_S, TICK_PERIOD_WALL_S
from sim_frontseat.simulation import Simulation

LOG_EVERY_STEPS = 10  # the vehicle's own log: 1 Hz mission time
STATUS_PERIOD_MISSION_S = 1.0
LAG_WARN_MISSION_S = 1.0  # this far behind its pace, it says so and re-times itself
# At the survey's end the backseat always computes (the detection, then the first plan), but
# its word that it does is a message away: at speed K that hop alone would cost K times its
# wall time. So the frontseat counts the handover itself as computing for this long (wall s),
# by when the backseat's own states have long arrived and take over.
HANDOVER_COMPUTE_WALL_S = 0.5


class FrontseatParams(VehicleRecordParams):
    speed: float = Field(50.0, gt=0, description="the most mission time may run, in mission "
                         "seconds per wall second; 1 is real time")
    compute_factor: float | None = Field(
        1.0, gt=0, description="while a service computes, mission seconds per wall second "
        "(1: the vehicle's computer is as fast as this host; 2: half as fast); never above "
        "`speed`; None: computation runs at `speed` too")
    lockstep_window_s: float = Field(
        0.0, ge=0, description="mission s the backseat's answers may trail the navigation (0: "
        "each step waits for the answer to the last fix, so the same answers fly the same "
        "mission at any speed)")
    lockstep_grace_s: float = Field(
        0.5, ge=0, description="wall s a step waits for the backseat's answer; 0: no lockstep")


class SimFrontseat(Service):
    name = "frontseat"
    Params = FrontseatParams
    owns_clock = True
    reads = (SETPOINT, FRONTSEAT_COMMAND, COMPUTE)
    writes = (CLOCK, NAV, FRONTSEAT_STATUS, FRONTSEAT_EVENT, MULTIBEAM, SURVEY_PLAN)

    @classmethod
    def mission_params(cls, setup: MissionSetup) -> dict[str, Any]:
        return {**VehicleRecordParams.of_mission(setup), "speed": setup.speed}

    async def run(self) -> None:
        scenario = self.params.scenario
        self.sim = Simulation(scenario)
        p = self.params
        self.clock = MasterClock(p.speed)
        # Real time (times the compute factor) while the backseat computes or has lapsed.
        self._slow_speed = min(p.compute_factor or 1.0, p.speed)
        if p.compute_factor:
            self.clock.set_compute_speed(self._slow_speed)
        self._computing = False
        self.ctx.use_clock(self.clock, now=lambda: self.sim.t)  # stamped in physics time
        self.record = FlightRecord()
        self.inputs = BackseatInputs(self.log)
        self.lockstep = Lockstep(window_s=p.lockstep_window_s, grace_s=p.lockstep_grace_s)
        self.answered = asyncio.Event()
        self.computing = ComputeWatch()
        self.setpoints = self.ctx.subscribe(SETPOINT)
        commands = self.ctx.subscribe(FRONTSEAT_COMMAND)
        compute = self.ctx.subscribe(COMPUTE)
        self.ctx.ready()
        await wait_for_crew(self.ctx, self.clock, p.wait_for, p.wait_timeout_s,
                            TICK_PERIOD_WALL_S, self.log)
        # Once the crew listens, so that even a raw listener (a recorder) has it at the dive.
        self.ctx.publisher(SURVEY_PLAN).put(survey_plan(scenario))
        self.clock.rebase(0.0)
        self._started_wall = time.monotonic()
        self.log.info("frontseat_start", scenario=scenario.name, speed=self.params.speed,
                      legs=len(self.sim.legs))
        try:
            await run_with_daemons(
                self._fly(), self.setpoints.feed(self._on_setpoint),
                commands.feed(self.inputs.on_command),
                compute.feed(lambda st: self.computing.on_state(st, time.monotonic())))
        finally:
            self._write_record()
            if self.params.timeline:
                timeline = self.sim.frontseat.protocol.timeline
                write_timeline(self.params.timeline, timeline)
                self.log.info("timeline_written", path=self.params.timeline,
                              entries=len(timeline))
        await asyncio.sleep(FLUSH_WALL_S)

    def _write_record(self) -> None:
        self.record.write(self.params.trajectory, self.params.flown, self.params.navigation)

    def _on_setpoint(self, sp: Setpoint) -> None:
        self.inputs.on_setpoint(sp)
        self.lockstep.on_setpoint(sp)
        if self.lockstep.kept_up(self.sim.t):
            self.answered.set()

    def _status(self):
        status = self.sim.frontseat.protocol.status(self.sim.t)
        # Setpoints the bus already refused (garbage, NaN, wrong schema) count as rejected.
        status.setpoints_rejected += self.setpoints.counters.rejected_total
        lock = self.lockstep
        status.lockstep_waits, status.lockstep_lapses = lock.waits, lock.lapses
        status.lockstep_wait_s = round(lock.wait_s, 3)
        status.computing = self._computing
        wall = time.monotonic() - self._started_wall
        status.real_time_factor = round(self.sim.t / wall, 2) if wall > 0.5 else None
        self.ctx.detail = (f"x{status.real_time_factor or 0:g} of real time; lockstep "
                           f"{lock.waits} waits, {lock.wait_s:.1f} s, {lock.lapses} lapses"
                           f"{'; computing' if self._computing else ''}")
        return status

    async def _keep_step(self) -> None:
        """Hold the next step until the backseat has answered, at most the grace (wall)."""
        sim, lock = self.sim, self.lockstep
        if lock.grace_s <= 0 or not lock.must_wait(sim.mode, sim.t):
            return
        self.answered.clear()
        started = time.monotonic()
        try:
            async with asyncio.timeout(lock.grace_s):
                await self.answered.wait()
            answered = True
        except TimeoutError:
            answered = False
        lock.waited(time.monotonic() - started, answered)
        if not answered:
            self.log.warning("backseat_lapsed", t_s=round(sim.t, 2), grace_s=lock.grace_s,
                             answered_t_s=None if math.isinf(lock.answered_s)
                             else round(lock.answered_s, 2))
        self.clock.rebase(sim.t + sim.dt_s)  # waited on purpose: not behind

    def _pace(self, pacer: TickPacer) -> None:
        """Real time (times the compute factor) while any service computes or the backseat has
        lapsed; else `speed`."""
        p = self.params
        busy = self.computing.active(time.monotonic()) if p.compute_factor else []
        if self.lockstep.lapsed:
            busy = [*busy, "lapsed backseat"]
        if bool(busy) == self._computing:
            return
        self._computing = bool(busy)
        speed = self._slow_speed if busy else p.speed
        self.clock.set_speed(speed, t_s=self.sim.t)
        pacer.reset(time.monotonic(), self.sim.t)
        self.log.info("compute_pacing", computing=busy, speed=speed, t_s=round(self.sim.t, 2))

    async def _fly(self) -> None:
        sim, clock = self.sim, self.clock
        nav = self.ctx.publisher(NAV)
        pings = self.ctx.publisher(MULTIBEAM)
        events = self.ctx.publisher(FRONTSEAT_EVENT)
        status = self.ctx.publisher(FRONTSEAT_STATUS)
        ticks = self.ctx.publisher(CLOCK)
        next_status = 0.0
        next_record = time.monotonic() + RECORD_EVERY_WALL_S
        p_compute = bool(self.params.compute_factor)
        ticks.put(clock.tick(sim.t, pace=min(clock.speed, UNMEASURED_PACE_MAX)))
        pacer = TickPacer(time.monotonic(), sim.t)
        status.put(self._status())
        while sim.mode is not Mode.ENDED:
            self._pace(pacer)
            await clock.sleep_until(sim.t + sim.dt_s)
            await self._keep_step()
            behind = clock.now() - (sim.t + sim.dt_s)
            if behind > LAG_WARN_MISSION_S:
                # The speed is a limit, not a promise: a host that cannot keep it is said (as
                # info: nothing is lost, mission time just runs slower), except at `max`.
                if clock.speed < SPEED_MAX:
                    self.log.info("simulation_behind", behind_s=round(behind, 2),
                                  speed=clock.speed)
                clock.rebase(sim.t + sim.dt_s)
            self.inputs.apply(sim)
            step = sim.step(ping=False)
            nav.put(step.nav)  # first: the backseat answers it while the ping is cast
            # The record keeps the truth, and beside it what the vehicle believed.
            self.record.add(sim.truth_nav(), row=sim.steps % LOG_EVERY_STEPS == 0
                            or sim.mode is Mode.ENDED, estimate=step.nav)
            if step.events or time.monotonic() >= next_record:  # on each event, and now and then
                self._write_record()
                next_record = time.monotonic() + RECORD_EVERY_WALL_S
            if step.ping_due:
                pings.put(sim.sound())
            for ev in step.events:
                if ev.kind == "survey_done" and p_compute:
                    self.computing.on_state(ComputeState(
                        service="frontseat", jobs=1, what="handover",
                        lease_s=HANDOVER_COMPUTE_WALL_S), time.monotonic())
                events.put(ev)
                self.log.info("frontseat_event", kind=ev.kind, mode=ev.mode.value,
                              reason=ev.reason)
            if step.events or sim.t >= next_status:
                status.put(self._status())
                next_status = sim.t + STATUS_PERIOD_MISSION_S
            tick, pace = pacer.due(time.monotonic(), sim.t, clock.speed)
            if tick:
                ticks.put(clock.tick(sim.t, pace=pace))
        ticks.put(clock.tick(sim.t))
        self.ctx.detail = f"ended at t={sim.t:.1f} s"
        self.log.info("frontseat_ended", t_s=round(sim.t, 1), pings=sim.pings)
