"""The mission handler as a service: it runs the mission extension from handover to done.

At the survey's end it sends a straight path ahead at once, as long as the first plan is
expected to take, so the frontseat sees setpoints well inside its deadline. On the detection
report it makes the subareas (inspection passes, then fill lanes, in a short order) and asks
the planner for the way from where the last path ends to the next one, sending each solution
to the follower as soon as it arrives, so planning stays ahead of the vehicle. A query that
fails is retried once, then its subarea is skipped. If the frontseat falls back to its idle
circle, the handler asks for control again and plans on from where the vehicle is. Progress
is kept in a checkpoint file, so a restarted handler carries on. When every subarea is done
it tells the frontseat, which surfaces.
"""

from __future__ import annotations

import asyncio
import math
from pathlib import Path as FilePath

import numpy as np
from pydantic import Field

from runtime.bus import QueryFailed
from runtime.service import Service
from schemas.base import Model
from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport
from schemas.files import FileError
from schemas.frontseat import FrontseatCommand, FrontseatStatus, Mode
from schemas.mission import MissionCheckpoint, MissionSpec, MissionStatus, Phase, SubareaState
from schemas.nav import NavState
from schemas.planning import FollowPath, Obstacle, Path, PlanRequest, Pose, VehicleLimits
from schemas.topics import (
    BATHYMETRY,
    DETECTION,
    FOLLOW_PATH,
    FRONTSEAT_COMMAND,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    MISSION_STATUS,
    NAV,
    PATH_PROGRESS,
    PLAN,
)
from services.mission_handler.checkpoint import load_checkpoint, save_checkpoint
from services.mission_handler.ordering import order
from services.mission_handler.subareas import densify, line_heading, subareas

STATUS_PERIOD_S = 1.0  # mission time
PLAN_OVERHEAD_S = 1.5  # wall, on top of a query's budget: smoothing, workers, messages
HOLD_SLACK_S = 20.0  # mission: a hold longer than needed by this much is cut
LOST_CONTROL = ("deadline_missed", "setpoint_timeout")


class Unreachable(Exception):
    """The planner could not get there, twice; the message says why."""


class HandlerParams(Model):
    mission: MissionSpec = Field(default_factory=MissionSpec)
    checkpoint: str | None = Field(None, description="progress file; resumed when present")
    plan_budget_s: float = Field(1.0, gt=0, description="planner budget per query, wall s")
    plan_timeout_s: float = Field(15.0, gt=0, description="give up on a query after, wall s")
    first_plan_s: float = Field(
        3.0, gt=0, description="expected wall time from handover to the first plan: detection "
        "and one query; the first straight path is that long in mission time")
    # The planner plans inside the vehicle's limits with room for the follower's tracking.
    turn_radius_factor: float = Field(1.1, ge=1.0)
    vertical_speed_factor: float = Field(0.85, gt=0, le=1.0)
    obstacle_margin_m: float = Field(5.0, ge=0)


class MissionHandler(Service):
    name = "mission"
    Params = HandlerParams
    reads = (FRONTSEAT_EVENT, FRONTSEAT_STATUS, NAV, DETECTION, BATHYMETRY, PATH_PROGRESS, PLAN)
    writes = (FOLLOW_PATH, FRONTSEAT_COMMAND, MISSION_STATUS)

    async def run(self) -> None:
        p = self.params
        self.spec = p.mission
        self.state = self._load()
        self.nav: NavState | None = None
        self.status: FrontseatStatus | None = None
        self.bathymetry: BathymetryModel | None = None
        self.phase = Phase.WAITING
        self.planning: str | None = None  # the subarea whose paths are being planned
        self.tail: Pose | None = None  # where the last path sent to the follower ends
        self.sent: list[tuple[str, float, str]] = []  # follower paths: id, length, kind
        self.progress_id: str | None = None
        self.progress_along = 0.0
        self.done_paths: set[str] = set()
        self.lost = asyncio.Event()  # the frontseat fell back to its idle circle
        self.seq = 0
        self.paths = self.ctx.publisher(FOLLOW_PATH)
        self.commands = self.ctx.publisher(FRONTSEAT_COMMAND)
        async with asyncio.TaskGroup() as tg:
            readers = [tg.create_task(c) for c in (
                self._read_nav(), self._read_status(), self._read_progress(),
                self._read_bathymetry(), self._read_events(), self._publish_status())]
            try:
                await self._mission()
                await asyncio.Event().wait()  # done: stay up, report, until stopped
            finally:
                for t in readers:
                    t.cancel()

    # -- what the handler hears --------------------------------------------------------------

    async def _read_nav(self) -> None:
        async for nav in self.ctx.subscribe(NAV):
            self.nav = nav

    async def _read_status(self) -> None:
        async for st in self.ctx.subscribe(FRONTSEAT_STATUS):
            self.status = st

    async def _read_bathymetry(self) -> None:
        async for b in self.ctx.subscribe(BATHYMETRY):
            self.bathymetry = b

    async def _read_progress(self) -> None:
        async for pr in self.ctx.subscribe(PATH_PROGRESS):
            self.progress_id, self.progress_along = pr.path_id, pr.along_m
            new = set(pr.done) - self.done_paths
            if new:
                self.done_paths |= new
                self._mark_done()

    async def _read_events(self) -> None:
        async for ev in self.ctx.subscribe(FRONTSEAT_EVENT):
            if ev.kind in LOST_CONTROL and self.state.handover_t_s is not None:
                self.log.warning("control_lost", kind=ev.kind, t_s=ev.t_s)
                self.lost.set()

    async def _publish_status(self) -> None:
        pub = self.ctx.publisher(MISSION_STATUS)
        async for t in self.ctx.clock.every(STATUS_PERIOD_S):
            subs = self.state.subareas
            flying = self._flying()
            phase = self.phase
            if phase in (Phase.PLANNING, Phase.INSPECTING, Phase.FILLING):
                # The phase is what the vehicle is doing; planning runs ahead of it.
                phase = (Phase.PLANNING if flying is None else
                         Phase.INSPECTING if flying.kind == "inspect" else Phase.FILLING)
            pub.put(MissionStatus(
                t_s=t, phase=phase, subareas_total=len(subs),
                subareas_done=sum(s.status == "done" for s in subs),
                subareas_skipped=sum(s.status == "skipped" for s in subs),
                current=flying.label if flying else None, planning=self.planning,
                detail=self.ctx.detail[:500]))

    def _flying(self) -> SubareaState | None:
        """The subarea whose path the follower is on (None: a hold path, or nothing yet)."""
        if self.progress_id is None:
            return None
        label = self.progress_id.partition("/")[0]  # path ids are label/what/seq
        return next((s for s in self.state.subareas if s.label == label), None)

    # -- the mission ----------------------------------------------------------------------------

    async def _mission(self) -> None:
        if self.state.mission_done:
            self.phase = Phase.DONE
            return
        if self.state.handover_t_s is None:
            self.state.handover_t_s = await self._wait_for_handover()
            self._save()
            self.phase = Phase.HANDOVER
            nav = await self._wait_nav()
            self.tail = Pose(north_m=nav.north_m, east_m=nav.east_m,
                             depth_m=self.spec.survey.depth, heading_rad=nav.heading_rad)
            self._hold(self.params.first_plan_s * self.ctx.clock.speed, mode="replace")
        else:
            self.log.info("resuming", checkpoint=self.params.checkpoint,
                          done=sum(s.status == "done" for s in self.state.subareas))
            await self._take_back("restarted")
        if self.state.detection is None:
            self.state.detection = await self._wait_for_detection()
            self._make_subareas(self.state.detection)
            self._save()
        self.phase = Phase.PLANNING
        while True:
            if self.lost.is_set():
                await self._take_back("the frontseat took control")
                continue
            pending = [s for s in self.state.subareas if s.status == "pending"]
            if pending:
                await self._fly(pending[0])
                continue
            if any(s.status == "planned" for s in self.state.subareas):
                await self.ctx.clock.sleep(1.0)  # all planned: wait until they are flown
                continue
            break
        self.commands.put(FrontseatCommand(t_s=self.ctx.clock.now(), kind="mission_done",
                                           reason=self._summary()))
        self.state.mission_done = True
        self._save()
        self.phase = Phase.DONE
        self.planning = None
        self.log.info("mission_done", summary=self._summary())

    async def _wait_for_handover(self) -> float:
        async for ev in self.ctx.subscribe(FRONTSEAT_EVENT):
            if ev.kind == "handover":
                self.log.info("handover", t_s=ev.t_s, deadline_s=ev.deadline_s)
                return ev.t_s
        raise asyncio.CancelledError

    async def _wait_nav(self) -> NavState:
        while self.nav is None:
            await self.ctx.clock.sleep(0.1)
        return self.nav

    async def _wait_for_detection(self) -> DetectionReport:
        reports = self.ctx.subscribe(DETECTION)
        while True:
            try:
                report = await reports.next(timeout_s=0.5)
            except TimeoutError:
                self._keep_ahead()
                continue
            # The bathymetry is published just before the report; give it a moment.
            for _ in range(20):
                if self.bathymetry is not None:
                    break
                await asyncio.sleep(0.05)
            self.log.info("detection_received", targets=len(report.targets),
                          gaps=len(report.gaps), detect_s=report.detect_s)
            return report

    def _make_subareas(self, report: DetectionReport) -> None:
        found = subareas(report.targets, report.gaps, self.spec, self.bathymetry)
        here = self.tail
        start = (here.north_m, here.east_m, here.depth_m) if here else found[0].entry if found \
            else (0.0, 0.0, 0.0)
        tour = order(start, found, climb_slope=self._limits().max_vertical_speed_mps
                     / self.spec.vehicle.speed)
        self.state.subareas = [
            SubareaState(label=s.label, kind=s.kind, ref_id=s.ref_id, lines=list(s.lines))
            for s in tour]
        self.log.info("subareas", order=[s.label for s in tour])

    # -- flying a subarea -------------------------------------------------------------------------

    async def _fly(self, sub: SubareaState) -> None:
        self.planning = sub.label
        self.phase = Phase.INSPECTING if sub.kind == "inspect" else Phase.FILLING
        ids: list[str] = []
        for k, (a, b) in enumerate(sub.lines):
            entry = Pose(north_m=a[0], east_m=a[1], depth_m=a[2],
                         heading_rad=line_heading((a, b)))
            try:
                transit = await self._plan_to(entry, sub, k)
            except Unreachable as exc:
                sub.status, sub.reason = "skipped", str(exc)
                self.planning = None
                self._save()
                # Lines already sent stay queued: they are flyable, and the tail is theirs.
                self.log.warning("subarea_skipped", label=sub.label, reason=sub.reason,
                                 lines_sent=k)
                return
            if self.lost.is_set():
                return  # taken back: this subarea is planned again from where the vehicle is
            if transit is not None:
                ids.append(self._send(transit, "transit", sub))
            line = Path(path_id=self._next_id(sub.label, "line"), points=densify(a, b),
                        speed_mps=self.spec.vehicle.speed)
            ids.append(self._send(line, sub.kind, sub))
        sub.status = "planned"
        sub.path_ids = ids
        self.planning = None
        self._save()
        self._mark_done()

    async def _plan_to(self, goal: Pose, sub: SubareaState, k: int) -> Path | None:
        """The planner's path from the tail to `goal` (None: already there), trying twice;
        Unreachable when both attempts fail."""
        reason = ""
        for attempt in (1, 2):
            self._keep_ahead()
            start = self.tail
            assert start is not None
            if math.dist((start.north_m, start.east_m, start.depth_m),
                         (goal.north_m, goal.east_m, goal.depth_m)) < 1.0:
                return None
            request = PlanRequest(
                request_id=self._next_id(sub.label, f"q{k}.{attempt}"), start=start,
                goal=goal, limits=self._limits(), budget_s=self.params.plan_budget_s * attempt,
                seed=self.seq, bathymetry=self.bathymetry, obstacles=self._obstacles())
            try:
                reply = await self.ctx.query(PLAN, request, timeout_s=self.params.plan_timeout_s)
            except QueryFailed as exc:
                reason = f"planner: {exc.reason}: {exc.detail}"[:500]
                self.log.warning("plan_failed", label=sub.label, attempt=attempt,
                                 reason=exc.reason, detail=exc.detail[:200])
                if exc.reason in ("invalid_request", "goal_invalid"):
                    break  # asking again cannot help
                continue
            self._last_planning_s = reply.planning_s
            self.log.info("plan_ok", label=sub.label, stage=reply.stage,
                          length_m=round(reply.length_m, 1), planning_s=round(reply.planning_s, 3))
            return reply.path.model_copy(update={"path_id": self._next_id(sub.label, "transit")})
        raise Unreachable(reason)

    def _send(self, path: Path, kind: str, sub: SubareaState | None, mode: str = "append") -> str:
        planning_s = getattr(self, "_last_planning_s", 0.0) if kind == "transit" else 0.0
        self.paths.put(FollowPath(t_s=self.ctx.clock.now(), path=path, mode=mode,
                                  label=sub.label if sub else "hold", kind=kind,
                                  ref_id=sub.ref_id if sub else None, planning_s=planning_s))
        if mode == "replace":
            self.sent.clear()
        self.sent.append((path.path_id, path.length_m, kind))
        self._last_path = path
        end = path.points[-1]
        prev = path.points[-2]
        self.tail = Pose(north_m=float(end[0]), east_m=float(end[1]), depth_m=float(end[2]),
                         heading_rad=math.atan2(end[1] - prev[1], end[0] - prev[0]) % (2 * math.pi))
        self._last_planning_s = 0.0
        return path.path_id

    # -- keeping control ------------------------------------------------------------------------

    def _queued_ahead_s(self) -> float:
        """Mission seconds of path the follower has before it runs dry."""
        ids = [pid for pid, _, _ in self.sent]
        if self.progress_id in ids:
            i = ids.index(self.progress_id)
            metres = self.sent[i][1] - self.progress_along + sum(m for _, m, _ in self.sent[i + 1:])
        else:
            metres = sum(m for pid, m, _ in self.sent if pid not in self.done_paths)
        return metres / self.spec.vehicle.speed

    def _keep_ahead(self) -> None:
        """Before a query, make the path queued ahead of the vehicle last about as long as
        the query may take: extend the tail straight on when it is shorter, and when the
        vehicle is on a hold path that runs on far longer, cut it there, so the plan starts
        where the vehicle will be when it comes and not at the far end of the hold."""
        if self.tail is None:
            return
        need_s = self._planning_mission_s()
        ahead_s = self._queued_ahead_s()
        if ahead_s < need_s:
            self._hold(need_s - ahead_s)
            return
        last_id, last_m, last_kind = self.sent[-1]
        on_it = self.progress_id == last_id
        if last_kind == "hold" and on_it and ahead_s > need_s + HOLD_SLACK_S:
            along = self.progress_along
            points = self._last_path.points
            keep = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1).cumsum()
            cut = int(np.searchsorted(keep, along + need_s * self.spec.vehicle.speed)) + 1
            first = int(np.searchsorted(keep, max(along - 2.0, 0.0)))
            if cut - first >= 2:
                short = Path(path_id=self._next_id("hold", "line"),
                             points=points[first:cut + 1], speed_mps=self.spec.vehicle.speed)
                self._send(short, "hold", None, mode="replace")
                self.log.info("hold_cut", length_m=round(short.length_m, 1),
                              was_m=round(last_m, 1))

    def _planning_mission_s(self) -> float:
        """Mission seconds one query may take: its budget, the smoothing and the messages,
        at the clock's speed (planning is wall time, the vehicle flies in mission time)."""
        return (self.params.plan_budget_s + PLAN_OVERHEAD_S) * self.ctx.clock.speed

    def _hold(self, mission_s: float, mode: str = "append") -> None:
        t = self.tail
        assert t is not None
        length = max(self.spec.vehicle.speed * mission_s, 20.0)
        a = (t.north_m, t.east_m, t.depth_m)
        b = (t.north_m + length * math.cos(t.heading_rad),
             t.east_m + length * math.sin(t.heading_rad), t.depth_m)
        path = Path(path_id=self._next_id("hold", "line"), points=densify(a, b, 2.0),
                    speed_mps=self.spec.vehicle.speed)
        self._send(path, "hold", None, mode=mode)
        self.log.info("hold", length_m=round(length, 1), mode=mode)

    async def _take_back(self, why: str) -> None:
        """After the frontseat took control (or a restart): plan on from the vehicle."""
        self.lost.clear()
        nav = await self._wait_nav()
        for s in self.state.subareas:
            if s.status == "planned" and not self._flown(s):
                s.status = "pending"  # its paths are about to be replaced
        self.tail = Pose(north_m=nav.north_m, east_m=nav.east_m, depth_m=nav.depth_m,
                         heading_rad=nav.heading_rad)
        self._hold(self._planning_mission_s(), mode="replace")
        if self.status is None or self.status.mode is not Mode.BACKSEAT:
            self.commands.put(FrontseatCommand(t_s=self.ctx.clock.now(),
                                               kind="request_control", reason=why))
        self.log.info("control_requested", reason=why)
        self._save()

    # -- bookkeeping ----------------------------------------------------------------------------

    def _flown(self, s: SubareaState) -> bool:
        return bool(s.path_ids) and s.path_ids[-1] in self.done_paths

    def _mark_done(self) -> None:
        changed = False
        for s in self.state.subareas:
            if s.status == "planned" and self._flown(s):
                s.status = "done"
                changed = True
                self.log.info("subarea_done", label=s.label)
        if changed:
            self._save()

    def _limits(self) -> VehicleLimits:
        v, p = self.spec.vehicle, self.params
        return VehicleLimits(speed_mps=v.speed, min_turn_radius_m=v.min_turn_radius
                             * p.turn_radius_factor,
                             max_vertical_speed_mps=v.max_vertical_speed * p.vertical_speed_factor,
                             min_altitude_m=v.min_altitude, max_depth_m=v.max_depth)

    def _obstacles(self) -> list[Obstacle]:
        report = self.state.detection
        if report is None:
            return []
        out = []
        m = self.params.obstacle_margin_m
        for t in report.targets:
            foot = (float(self.bathymetry.depth_at(*t.center_m)) if self.bathymetry
                    else t.top_depth_m + t.size_m[2])
            out.append(Obstacle(center_m=t.center_m, size_m=(t.size_m[0] + 2 * m,
                                t.size_m[1] + 2 * m), yaw_rad=t.yaw_rad,
                                top_depth_m=t.top_depth_m - m, bottom_depth_m=foot + 1.0))
        return out

    def _next_id(self, label: str, what: str) -> str:
        self.seq += 1
        return f"{label}/{what}/{self.seq}"

    def _summary(self) -> str:
        subs = self.state.subareas
        done = sum(s.status == "done" for s in subs)
        skipped = [f"{s.label} ({s.reason})" for s in subs if s.status == "skipped"]
        text = f"{done} of {len(subs)} subareas done"
        return text + (f"; skipped: {', '.join(skipped)}" if skipped else "")

    def _load(self) -> MissionCheckpoint:
        path = self.params.checkpoint
        if path and FilePath(path).exists():
            try:
                return load_checkpoint(path)
            except FileError as exc:
                self.log.error("checkpoint_unreadable", error=str(exc))
        return MissionCheckpoint()

    def _save(self) -> None:
        if self.params.checkpoint:
            save_checkpoint(self.params.checkpoint, self.state)

