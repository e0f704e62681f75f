"""The mission handler as a service: the wiring around its core (`core.py`, the decisions).

What it hears (frontseat events, the detection reports and bathymetry, the follower's progress,
plan and detect replies, a tick ten times a wall second) goes through one inbox into the core,
with the newest navigation and frontseat status; what the core returns is done here: paths to
the follower, commands to the frontseat, queries to the planner and the detector, the
checkpoint saved.
"""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from runtime.bus import QueryFailed
from runtime.service import Service
from runtime.tasks import run_with_daemons
from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport, DetectRequest, RelocateRequest, Relocation
from schemas.files import FileError
from schemas.frontseat import FrontseatEvent
from schemas.mission import MissionCheckpoint, MissionSetup
from schemas.planning import PathProgress, PlanReply, PlanRequest
from schemas.topics import (
    BATHYMETRY,
    DETECT,
    DETECTION,
    DRIFT,
    FOLLOW_PATH,
    FRONTSEAT_COMMAND,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    MISSION_STATUS,
    NAV,
    PATH_PROGRESS,
    PLAN,
    RELOCATE,
)
from services.mission_handler.actions import (
    Action,
    AskDetector,
    AskPlanner,
    AskRelocate,
    Now,
    PublishDrift,
    SaveCheckpoint,
    SendCommand,
    SendPath,
)
from services.mission_handler.checkpoint import load_checkpoint, save_checkpoint
from services.mission_handler.core import MissionCore
from services.mission_handler.params import HandlerParams
from services.mission_handler.stage import Stage

STATUS_PERIOD_MISSION_S = 1.0
TICK_WALL_S = 0.1  # what waits on wall time is looked at this often


@dataclass(frozen=True)
class PlanFailed:
    request_id: str
    reason: str
    detail: str


@dataclass(frozen=True)
class DetectAnswered:
    report: DetectionReport | None  # None: the query failed, for `reason`
    reason: str = ""


@dataclass(frozen=True)
class Relocated:
    target_id: int
    found: Relocation | None  # None: the query failed, for `reason`
    reason: str = ""


class Tick:
    pass


class MissionHandler(Service):
    name = "mission"
    Params = HandlerParams
    reads = (FRONTSEAT_EVENT, FRONTSEAT_STATUS, NAV, DETECTION, BATHYMETRY, PATH_PROGRESS, PLAN,
             DETECT, RELOCATE)
    writes = (FOLLOW_PATH, FRONTSEAT_COMMAND, MISSION_STATUS, DRIFT)

    @classmethod
    def mission_params(cls, setup: MissionSetup) -> dict[str, Any]:
        return {"mission": setup.spec.model_dump(mode="json"),
                "checkpoint": setup.file("checkpoint"), "mission_id": setup.mission_id}

    async def run(self) -> None:
        ctx = self.ctx
        self.core = MissionCore(self.params, self._load(), self.log)
        self.nav = ctx.latest(NAV)
        self.frontseat = ctx.latest(FRONTSEAT_STATUS)
        self.paths = ctx.publisher(FOLLOW_PATH)
        self.commands = ctx.publisher(FRONTSEAT_COMMAND)
        self.drift = ctx.publisher(DRIFT)
        self.inbox: asyncio.Queue = asyncio.Queue()
        feeds = [ctx.subscribe(t).feed(self.inbox.put_nowait)
                 for t in (FRONTSEAT_EVENT, DETECTION, BATHYMETRY, PATH_PROGRESS)]
        ctx.ready()
        async with asyncio.TaskGroup() as self.queries:
            await run_with_daemons(self._handle(), *feeds, self._tick(), self._publish_status())

    def _now(self) -> Now:
        clock = self.ctx.clock
        return Now(t_s=clock.now(), compute_speed=clock.compute_speed, nav=self.nav.value,
                   frontseat=self.frontseat.value, wall_s=time.monotonic())

    async def _handle(self) -> None:
        core = self.core
        if core.stage is Stage.RESUMING:
            self.log.info("resuming_from", checkpoint=self.params.checkpoint)
        while True:
            item = await self.inbox.get()
            now = self._now()
            match item:
                case Tick():
                    actions = core.on_tick(now)
                case PlanFailed(request_id, reason, detail):
                    actions = core.on_plan_failed(request_id, reason, detail, now)
                case PlanReply():
                    actions = core.on_plan_reply(item, now)
                case DetectAnswered(report, reason):
                    actions = core.on_detect_answered(report, reason, now)
                case Relocated(target_id, found, reason):
                    actions = core.on_relocated(target_id, found, reason, now)
                case FrontseatEvent():
                    actions = core.on_event(item, now)
                case DetectionReport():
                    actions = core.on_detection(item, now)
                case BathymetryModel():
                    actions = core.on_bathymetry(item, now)
                case PathProgress():
                    actions = core.on_progress(item, now)
                case _:
                    raise TypeError(f"the mission handler was handed a {type(item).__name__}")
            self._do(actions)
            # The exceptions to the runtime's own lease: see MissionCore.awaiting_computation.
            self.ctx.computing.hold("mission", core.awaiting_computation())

    def _do(self, actions: list[Action]) -> None:
        for action in actions:
            match action:
                case SendPath(message):
                    self.paths.put(message)
                case SendCommand(message):
                    self.commands.put(message)
                case AskPlanner(request):
                    self.queries.create_task(self._ask(request))
                case AskDetector(request):
                    self.queries.create_task(self._ask_detector(request))
                case AskRelocate(request):
                    self.queries.create_task(self._relocate(request))
                case PublishDrift(message):
                    self.drift.put(message)
                case SaveCheckpoint(state):
                    self._save(state)

    async def _ask(self, request: PlanRequest) -> None:
        try:
            reply = await self.ctx.query(PLAN, request, timeout_s=self.params.plan_timeout_s)
        except QueryFailed as exc:
            self.inbox.put_nowait(PlanFailed(request.request_id, exc.reason, exc.detail))
            return
        self.inbox.put_nowait(reply)

    async def _ask_detector(self, request: DetectRequest) -> None:
        try:
            report = await self.ctx.query(DETECT, request,
                                          timeout_s=self.params.detect_timeout_s)
        except QueryFailed as exc:
            self.inbox.put_nowait(DetectAnswered(None, f"{exc.reason}: {exc.detail}"[:300]))
            return
        self.inbox.put_nowait(DetectAnswered(report))

    async def _relocate(self, request: RelocateRequest) -> None:
        try:
            found = await self.ctx.query(RELOCATE, request,
                                         timeout_s=self.params.relocate_timeout_s)
        except QueryFailed as exc:
            self.inbox.put_nowait(Relocated(request.target_id, None,
                                            f"{exc.reason}: {exc.detail}"[:300]))
            return
        self.inbox.put_nowait(Relocated(request.target_id, found))

    async def _tick(self) -> None:
        while True:
            await asyncio.sleep(TICK_WALL_S)
            self.inbox.put_nowait(Tick())

    async def _publish_status(self) -> None:
        pub = self.ctx.publisher(MISSION_STATUS)
        async for t in self.ctx.clock.every(STATUS_PERIOD_MISSION_S):
            pub.put(self.core.status(t, self.ctx.detail))

    def _load(self) -> MissionCheckpoint:
        """This mission's checkpoint, if it left one; never another mission's."""
        path, mine = self.params.checkpoint, self.params.mission_id
        if path and Path(path).exists():
            try:
                state = load_checkpoint(path)
            except FileError as exc:
                self.log.error("checkpoint_unreadable", error=str(exc))
            else:
                if state.mission_id == mine:
                    return state
                self.log.warning("checkpoint_of_another_mission", path=path,
                                 theirs=state.mission_id, ours=mine)
        return MissionCheckpoint(mission_id=mine)

    def _save(self, state: MissionCheckpoint) -> None:
        if self.params.checkpoint:
            save_checkpoint(self.params.checkpoint, state)
