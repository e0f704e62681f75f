"""The plan queries, one at a time: the subarea being planned (the job), the way to each of its
lines asked for from the end of the path ahead, each answer sent on with its line, a failed
query retried once with twice the budget, a missing planner asked again with back-off, and
the planning times measured, so that holds are sized for the slowest of the latest."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport
from schemas.mission import SubareaState
from schemas.planning import PlanReply, PlanRequest, Pose, Route
from services.mission_handler.absence import Absent, still_absent
from services.mission_handler.actions import AskPlanner, Ids, Now, Outbox
from services.mission_handler.params import HandlerParams
from services.mission_handler.path_ahead import PathAhead
from services.mission_handler.problem import limits, obstacles
from services.mission_handler.subareas import densify, line_heading
from services.mission_handler.tour import Tour

PLAN_OVERHEAD_WALL_S = 1.5  # on top of a query's budget: smoothing, workers, messages
PLANS_REMEMBERED = 5  # holds are sized for the slowest of the latest queries
FINAL_PLAN_FAILURES = ("invalid_request", "goal_invalid")  # asking again cannot help


@dataclass
class Job:
    """The subarea whose paths are being planned: which line, which attempt."""

    sub: SubareaState
    line: int = 0
    attempt: int = 1
    path_ids: list[str] = field(default_factory=list)
    reason: str = ""
    asked: str | None = None  # the request in flight...
    asked_wall_s: float = 0.0  # ...since this wall time
    absent: Absent | None = None  # no planner was there at the last ask


class PlanQueue:
    def __init__(self, params: HandlerParams, ahead: PathAhead, tour: Tour, ids: Ids,
                 out: Outbox, log: Any) -> None:
        self.params = params
        self.ahead = ahead
        self.tour = tour
        self.ids = ids
        self.out = out
        self.log = log
        self.job: Job | None = None
        self.walls: list[float] = []  # wall s from asking to the answer, the latest last

    @property
    def label(self) -> str | None:
        """The subarea being planned."""
        return self.job.sub.label if self.job else None

    def asked(self) -> bool:
        return self.job is not None and self.job.asked is not None

    def backing_off(self, t_s: float) -> bool:
        """No planner at the last ask, and not yet time to ask again."""
        return self.job is not None and self.job.absent is not None \
            and self.job.absent.waiting(t_s)

    def expected_wall_s(self) -> float:
        """Wall seconds one query may take: its budget, the smoothing and the messages, or the
        slowest of the latest queries if longer."""
        return max([self.params.plan_budget_s + PLAN_OVERHEAD_WALL_S, *self.walls])

    def mission_s(self, compute_speed: float) -> float:
        """The same in mission seconds, at what computing costs the mission."""
        return self.expected_wall_s() * compute_speed

    def start(self, sub: SubareaState) -> None:
        self.job = Job(sub)

    def drop(self) -> None:
        """Taken back: the job's subarea is planned again from where the vehicle is."""
        self.job = None

    def next(self, now: Now, bathymetry: BathymetryModel | None,
             detection: DetectionReport | None) -> bool:
        """Ask for the way to the job's next line, or send the line at once when the path
        ahead already ends there; True once the job's last line is sent (it is planned)."""
        job = self.job
        assert job is not None
        sub = job.sub
        while job.line < len(sub.lines):
            a, b = sub.lines[job.line]
            goal = Pose(north_m=a[0], east_m=a[1], depth_m=a[2],
                        heading_rad=line_heading((a, b)))
            tail = self.ahead.tail
            assert tail is not None
            if math.dist((tail.north_m, tail.east_m, tail.depth_m), a) < 1.0:
                self._send_line(job, None, now)  # on from where the path ahead ends
                continue
            self.ahead.keep_ahead(self.mission_s(now.compute_speed), now)
            start = self.ahead.tail
            assert start is not None
            p = self.params
            request = PlanRequest(
                request_id=self.ids.next(sub.label, f"q{job.line}.{job.attempt}"), start=start,
                goal=goal, limits=limits(p), budget_s=p.plan_budget_s * job.attempt,
                seed=self.ids.seq, bathymetry=bathymetry,
                obstacles=obstacles(detection, bathymetry, p.obstacle_margin_m))
            job.asked = request.request_id
            job.asked_wall_s = now.wall_s
            self.out.put(AskPlanner(request))
            return False
        self.tour.planned(sub, job.path_ids)
        self.job = None
        self.out.save()
        return True

    def _send_line(self, job: Job, transit: Route | None, now: Now,
                   planning_s: float = 0.0) -> None:
        sub = job.sub
        a, b = sub.lines[job.line]
        if transit is not None:
            job.path_ids.append(self.ahead.send(transit, "transit", sub, now,
                                                planning_s=planning_s))
        line = Route(path_id=self.ids.next(sub.label, "line"), points=densify(a, b),
                     speed_mps=self.params.mission.vehicle.speed)
        job.path_ids.append(self.ahead.send(line, sub.kind, sub, now))
        job.line += 1
        job.attempt = 1

    def _measured(self, job: Job, now: Now) -> None:
        self.walls = [*self.walls, max(now.wall_s - job.asked_wall_s, 0.0)][-PLANS_REMEMBERED:]

    def _ours(self, request_id: str) -> Job | None:
        """The job whose query this answers (None: a question no longer asked)."""
        job = self.job
        if job is None or request_id != job.asked:
            return None
        job.asked = None
        return job

    def answered(self, reply: PlanReply, now: Now, lost: bool) -> None:
        """The way to the job's line: sent on with the line, unless control was lost
        meanwhile (then the subarea is planned again from where the vehicle is)."""
        job = self._ours(reply.request_id)
        if job is None:
            return
        job.absent = None
        self._measured(job, now)
        sub = job.sub
        self.log.info("plan_ok", label=sub.label, stage=reply.stage,
                      length_m=round(reply.length_m, 1), planning_s=round(reply.planning_s, 3))
        transit_id = self.ids.next(sub.label, "transit")
        if lost:
            self.job = None
            return
        transit = reply.path.model_copy(update={"path_id": transit_id})
        self._send_line(job, transit, now, planning_s=reply.planning_s)

    def failed(self, request_id: str, reason: str, detail: str, now: Now) -> None:
        """The query failed: a missing planner is asked again with back-off, up to
        `service_wait_s`; any other failure is retried once with twice the budget, unless
        asking again cannot help; then the subarea is skipped, saying why."""
        job = self._ours(request_id)
        if job is None:
            return
        self._measured(job, now)
        if reason == "no_queryable":
            job.absent, waited, retry_in = still_absent(job.absent, now.t_s,
                                                        self.params.service_wait_s)
            if retry_in is not None:
                self.log.warning("planner_absent", label=job.sub.label,
                                 waited_s=round(waited, 1), retry_in_s=retry_in)
                return
            job.reason = (f"planner: not there for {waited:.0f} s of mission time "
                          f"(the limit: {self.params.service_wait_s:g} s)")
            self.log.warning("plan_failed", label=job.sub.label, reason="no_planner",
                             waited_s=round(waited, 1))
            self._skip(job)
            return
        job.absent = None
        job.reason = f"planner: {reason}: {detail}"[:500]
        self.log.warning("plan_failed", label=job.sub.label, attempt=job.attempt,
                         reason=reason, detail=detail[:200])
        if reason in FINAL_PLAN_FAILURES or job.attempt >= 2:
            self._skip(job)
        else:
            job.attempt += 1

    def _skip(self, job: Job) -> None:
        self.job = None
        self.tour.skip(job.sub, job.reason, lines_sent=job.line)
        self.out.save()
