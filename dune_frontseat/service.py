"""The DUNE frontseat bridge: LSTS DUNE's simulated LAUV flies the vehicle, and to the rest of
the system this service is the frontseat (the same topics, modes, events and record files as
ours).

It starts DUNE (which must run in a private network namespace), speaks IMC to its backseat
server, owns the mission clock at real time (DUNE runs in real time only), loads the survey as
a DUNE plan ending in FollowReference, turns DUNE's navigation into ours and our setpoints
into Reference messages, and reports DUNE's own decisions (its timeout, its plan's end) as
our modes. Multibeam pings come from the payload service, fed by this navigation.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections import deque
from pathlib import Path
from typing import Any

import imcpy
import numpy as np
from pydantic import Field

from dune_frontseat import dune, imc
from dune_frontseat.link import ImcLink, LinkError
from dune_frontseat.modes import DuneModes, PlanState
from dune_frontseat.survey_plan import HANDOVER_ID, waypoints
from dune_frontseat.translate import FixClock, local_frame, nav_state, reference
from runtime.clock import MasterClock
from runtime.crew import wait_for_crew
from runtime.service import Service
from runtime.tasks import run_with_daemons
from schemas.frontseat import FrontseatCommand, Mode
from schemas.geodesy import LocalFrame
from schemas.mission import MissionSetup
from schemas.nav import NavState, Setpoint
from schemas.topics import (
    CLOCK,
    FRONTSEAT_COMMAND,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    NAV,
    SETPOINT,
    SURVEY_PLAN,
)
from sim_frontseat.payload.payload import Payload
from sim_frontseat.protocol.envelope import Command, Envelope
from sim_frontseat.protocol.params import VehicleRecordParams
from sim_frontseat.protocol.record import RECORD_EVERY_WALL_S, FlightRecord, write_timeline
from sim_frontseat.protocol.survey import survey_plan
from sim_frontseat.protocol.ticks import FLUSH_WALL_S, TICK_PERIOD_WALL_S

NAV_PERIOD_MISSION_S = 0.1  # our navigation: 10 Hz, of DUNE's 20
DEPTH_RATE_WINDOW_MISSION_S = 3.0
# DUNE runs in real time only: its mission clock keeps wall time, and the bridge's own loops
# sleep wall seconds.
STATUS_PERIOD_WALL_S = 1.0
REFERENCE_PERIOD_WALL_S = 0.5  # References at 2 Hz: DUNE replans its path on each new one
PLAN_REQUEST = 1


class DuneParams(VehicleRecordParams):
    dune_binary: str | None = Field(None, description="DUNE's binary; default: built once "
                                    "into the cache (~/.cache/auv/dune) from ../shared/dune")
    run_dir: str = Field(".", description="where DUNE's configuration and log go")
    host: str = Field("127.0.0.1", description="DUNE's backseat server")
    port: int = Field(dune.BACKSEAT_PORT, gt=0, lt=65536)
    start_timeout_s: float = Field(60.0, gt=0, description="wall s for DUNE to come up")
    lookahead_m: float = Field(
        30.0, gt=15.0, description="a setpoint becomes the point this far ahead on its "
        "heading; beyond DUNE's 15 m arrival radius, or DUNE would circle it")
    reference_timeout_s: float = Field(
        1.0, gt=0, description="a setpoint older than this (mission s) is not sent on: a "
        "silent backseat must look silent to DUNE")
    surface_timeout_s: float = Field(
        180.0, gt=0, description="after mission done, the most to wait for the surface (mission s)")


class DuneFrontseat(Service):
    name = "frontseat"
    Params = DuneParams
    owns_clock = True
    reads = (SETPOINT, FRONTSEAT_COMMAND)
    writes = (CLOCK, NAV, FRONTSEAT_STATUS, FRONTSEAT_EVENT, SURVEY_PLAN)

    @classmethod
    def mission_params(cls, setup: MissionSetup) -> dict[str, Any]:
        return {**VehicleRecordParams.of_mission(setup), "run_dir": setup.run_dir}

    async def run(self) -> None:
        p = self.params
        self.scenario = p.scenario
        try:
            # A first build takes minutes: off the loop, which meanwhile answers for health.
            binary = Path(p.dune_binary) if p.dune_binary else await asyncio.to_thread(dune.binary)
        except dune.DuneUnavailable as exc:
            raise RuntimeError(str(exc)) from None
        if not dune.in_private_network():
            raise RuntimeError("DUNE broadcasts on every interface: run it inside a private "
                               "network namespace (`unshare -n`; `auv run --frontseat dune` "
                               "does)")
        self.clock = MasterClock(1.0)
        self.ctx.use_clock(self.clock)
        self.modes = DuneModes(self.scenario, HANDOVER_ID)
        self.payload = Payload(self.scenario)  # its seabed gives the altitude
        self.envelope = Envelope(self.scenario.vehicle, self.payload.world)
        self.record = FlightRecord(trajectory_source="estimate")  # DUNE knows no truth
        self.nav: NavState | None = None
        self._depths: deque[tuple[float, float]] = deque()  # (t_s, depth_m), the last seconds
        self.frame: LocalFrame | None = None
        self.fix_clock = FixClock()
        self.setpoint: Setpoint | None = None
        self.dived = asyncio.Event()  # the survey plan has gone to DUNE: mission time runs
        self.ended = asyncio.Event()
        self.dune_ready = asyncio.Event()
        self.events = self.ctx.publisher(FRONTSEAT_EVENT)
        self.status_out = self.ctx.publisher(FRONTSEAT_STATUS)
        self.nav_out = self.ctx.publisher(NAV)
        setpoints = self.ctx.subscribe(SETPOINT)
        commands = self.ctx.subscribe(FRONTSEAT_COMMAND)
        run_dir = Path(p.run_dir)
        config_dir, config = dune.write_config(self.scenario, run_dir / "dune-etc")
        binary = dune.instance(binary, run_dir / "dune-bin")
        log_path = run_dir / f"{self.scenario.name}.dune.log"
        with log_path.open("w") as dune_log:
            proc = await asyncio.create_subprocess_exec(
                *dune.command(binary, config_dir, config), cwd=str(binary.parent),
                stdin=asyncio.subprocess.DEVNULL, stdout=dune_log, stderr=dune_log)
            self.log.info("dune_started", pid=proc.pid, binary=str(binary),
                          max_pitch_deg=round(dune.max_pitch_deg(self.scenario), 2),
                          log=str(log_path))
            try:
                try:
                    self.link = await ImcLink.connect(p.host, p.port, dune.VEHICLE_ID,
                                                      p.start_timeout_s)
                except LinkError as exc:
                    raise RuntimeError(str(exc)) from None
                self.ctx.ready()
                self.setpoints_rejected = setpoints.counters
                await run_with_daemons(
                    self._mission(), self._hear(), self._references(), self._ticks(),
                    setpoints.feed(self._on_setpoint), commands.feed(self._on_command))
            finally:
                self._write_record()
                with contextlib.suppress(Exception):
                    await self.link.close()
                if proc.returncode is None:
                    proc.terminate()
                    try:
                        await asyncio.wait_for(proc.wait(), 10.0)
                    except TimeoutError:
                        proc.kill()
                        await proc.wait()
                self.log.info("dune_stopped", exit=proc.returncode)
        await asyncio.sleep(FLUSH_WALL_S)

    # -- the mission ----------------------------------------------------------------------------

    async def _mission(self) -> None:
        p = self.params
        try:
            async with asyncio.timeout(p.start_timeout_s):
                await self.dune_ready.wait()
        except TimeoutError:
            raise RuntimeError(f"DUNE did not reach SERVICE with navigation within "
                               f"{p.start_timeout_s:g} s") from None
        await wait_for_crew(self.ctx, self.clock, p.wait_for, p.wait_timeout_s,
                            TICK_PERIOD_WALL_S, self.log)
        assert self.frame is not None
        # DUNE's own geodetic frame, the scenario's origin or else where DUNE starts.
        self.ctx.publisher(SURVEY_PLAN).put(survey_plan(self.scenario).model_copy(
            update={"origin_rad": (self.frame.lat_rad, self.frame.lon_rad)}))
        plan = imc.survey_plan(waypoints(self.scenario, self.frame),
                               self.scenario.frontseat.handover_deadline,
                               self.scenario.frontseat.loiter_radius)
        self.clock.rebase(0.0)
        self.dived.set()
        self.link.send(imc.start_plan(imc.SURVEY_PLAN_ID, plan, PLAN_REQUEST))
        self.log.info("frontseat_start", scenario=self.scenario.name, frontseat="dune",
                      waypoints=len(plan.maneuvers) - 1)
        self._publish_status()
        surfaced_by: float | None = None
        while not self.ended.is_set():
            await asyncio.sleep(STATUS_PERIOD_WALL_S)
            t = self.clock.now()
            if self.modes.timer(t):
                self.link.send(imc.stop_plan(PLAN_REQUEST))
            if self.modes.protocol.mode is Mode.SURFACE:
                surfaced_by = surfaced_by or t + p.surface_timeout_s
                if t > surfaced_by:
                    self.log.warning("not_surfaced", waited_s=p.surface_timeout_s)
                    break
            self._flush_events()
            self._publish_status()
        self._publish_status()

    async def _hear(self) -> None:
        async for msg in self.link.messages():
            if msg.src != dune.VEHICLE_ID:
                continue
            name = msg.msg_name
            if name == "EstimatedState":
                self._on_estimated_state(msg)
            elif not self.dived.is_set():
                if name == "VehicleState" and msg.op_mode.name == "SERVICE" and self.frame:
                    self.dune_ready.set()
            elif name == "PlanControlState":
                nav = self.nav
                self.modes.on_plan(self.clock.now(), PlanState(
                    msg.state.name, msg.plan_id, msg.man_id, msg.last_outcome.name),
                    nav.north_m if nav else 0.0, nav.east_m if nav else 0.0,
                    nav.heading_rad if nav else 0.0)
            elif name == "FollowRefState":
                self.modes.on_follow_ref(self.clock.now(), msg.state.name)
            elif name == "VehicleState":
                self.modes.on_vehicle(msg.op_mode.name, msg.last_error)
            self._flush_events()
        raise RuntimeError("DUNE closed the IMC connection")

    def _on_estimated_state(self, es: imcpy.EstimatedState) -> None:
        fix = imc.fix_of(es)
        if self.frame is None:
            self.frame = local_frame(self.scenario, fix)
        if not self.dived.is_set():
            return
        t = self.fix_clock.mission_t(es.timestamp, self.clock.now())
        if self.nav is not None and t < self.nav.t_s:  # never back in time
            t = self.nav.t_s
        north, east = self.frame.to_local(*fix.position())
        altitude = self.payload.altitude_m(north, east, fix.depth_m)
        nav = nav_state(fix, t, self.frame, altitude)
        # The depth rate is DUNE's depth's own: the least-squares slope over the last few
        # seconds. Its vz is the body's velocity turned by its attitude, which near the
        # surface said 0.3 m/s down while the depth went 0.1 m/s and spikes as it surfaces;
        # its depth itself jumps by a decimetre from one fix to the next, so that a one
        # second difference read 0.36 m/s in a climb of 0.15.
        self._depths.append((t, fix.depth_m))
        while t - self._depths[0][0] > DEPTH_RATE_WINDOW_MISSION_S:
            self._depths.popleft()
        ts = np.array([x[0] for x in self._depths])
        ds = np.array([x[1] for x in self._depths])
        spread = float(np.sum((ts - ts.mean()) ** 2))
        rate = float(np.sum((ts - ts.mean()) * (ds - ds.mean())) / spread) if len(ts) > 4 \
            and ts[-1] - ts[0] > 0.5 else 0.0
        nav = nav.model_copy(update={"depth_rate_mps": rate})
        self.modes.on_depth(t, nav.depth_m)
        if self.nav is None or t >= self.nav.t_s + NAV_PERIOD_MISSION_S - 1e-6:
            self.nav_out.put(nav)
            # A row in each second of mission time, the first fix of it.
            row = self.nav is None or math.floor(t) > math.floor(self.nav.t_s)
            self.record.add(nav, row=row)
            if abs(nav.depth_rate_mps) > self.scenario.vehicle.max_vertical_speed:
                self.log.warning("vertical_speed_over", t_s=round(t, 2),
                                 depth_rate_mps=round(nav.depth_rate_mps, 3),
                                 depth_m=round(nav.depth_m, 2),
                                 mode=self.modes.protocol.mode.value)
            self.nav = nav
        if self.modes.protocol.mode is Mode.ENDED:
            self.ended.set()

    async def _ticks(self) -> None:
        ticks = self.ctx.publisher(CLOCK)
        next_write = time.monotonic() + RECORD_EVERY_WALL_S
        await self.dived.wait()  # until then, wait_for_crew sends the paused ticks
        while True:
            ticks.put(self.clock.tick(pace=1.0))
            if time.monotonic() >= next_write:
                self._write_record()
                next_write = time.monotonic() + RECORD_EVERY_WALL_S
            await asyncio.sleep(TICK_PERIOD_WALL_S)

    # -- the backseat's side ----------------------------------------------------------------------

    def _on_setpoint(self, sp: Setpoint) -> None:
        t = self.clock.now()
        if self.modes.protocol.screen(t, sp) == "taken" and self.modes.steers(t):
            self.setpoint = sp

    async def _references(self) -> None:
        """The newest setpoint to DUNE as a Reference, while it is fresh: one that stopped
        coming must look to DUNE like the silence it is."""
        sent: Setpoint | None = None
        while True:
            await asyncio.sleep(REFERENCE_PERIOD_WALL_S)
            sp, nav, frame, t = self.setpoint, self.nav, self.frame, self.clock.now()
            if sp is None or nav is None or frame is None or not self.modes.steers(t):
                continue
            if t - sp.t_s > self.params.reference_timeout_s:
                continue
            cmd = Command(sp.heading_rad, sp.depth_m, sp.surge_mps)
            safe = self.envelope.clamp(cmd, nav.north_m, nav.east_m)
            if sp is not sent:
                self.modes.protocol.accepted(t, clamped=safe != cmd)
            clamped = sp.model_copy(update={"depth_m": safe.depth_m, "surge_mps": safe.surge_mps})
            self.link.send(imc.reference_message(
                reference(nav, clamped, frame, self.params.lookahead_m)))
            sent = sp
            await self.link.drain()

    def _on_command(self, cmd: FrontseatCommand) -> None:
        t = self.clock.now()
        if cmd.kind == "request_control":
            if self.modes.request_control(t, cmd.reason):
                self.setpoint = None
                self.link.send(imc.start_plan(imc.BACKSEAT_PLAN_ID, imc.backseat_plan(
                    self.scenario.frontseat.handover_deadline,
                    self.scenario.frontseat.loiter_radius), PLAN_REQUEST))
                self.log.info("backseat_maneuver_restarted", reason=cmd.reason)
        elif cmd.kind == "mission_done":
            running = self.modes.maneuver_running
            if not self.modes.protocol.mission_done(t, cmd.reason):
                pass
            elif running and self.nav and self.frame:
                here = self.nav
                end = Setpoint(t_s=t, heading_rad=here.heading_rad, depth_m=0.0, surge_mps=0.0)
                self.link.send(imc.reference_message(
                    reference(here, end, self.frame, self.params.lookahead_m), done=True))
            else:  # a maneuver asked for may still be starting: no more of it
                self.link.send(imc.stop_plan(PLAN_REQUEST))
        self._flush_events()

    # -- what it says -----------------------------------------------------------------------------

    def _flush_events(self) -> None:
        events = self.modes.protocol.take_events()
        for ev in events:
            self.events.put(ev)
            self.log.info("frontseat_event", kind=ev.kind, mode=ev.mode.value, reason=ev.reason)
        if events:
            self._publish_status()
            self._write_record()

    def _publish_status(self) -> None:
        status = self.modes.protocol.status(self.clock.now())
        status.setpoints_rejected += self.setpoints_rejected.rejected_total
        status.real_time_factor = 1.0
        self.status_out.put(status)
        m = self.modes
        self.ctx.detail = (f"DUNE: {m.protocol.mode.value}; plan {m.plan.state if m.plan else '-'}"
                           f" {m.plan.man_id if m.plan else ''}; follow-ref {m.follow or '-'}; "
                           f"IMC {self.link.received} in, {self.link.sent} out")

    def _write_record(self) -> None:
        p = self.params
        self.record.write(p.trajectory, p.flown, p.navigation)
        if p.timeline:
            write_timeline(p.timeline, self.modes.protocol.timeline)
