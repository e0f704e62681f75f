"""The mission handler's decisions, with no bus: fed what the handler hears and the time,
it returns what to do (paths for the follower, frontseat commands, plan queries, saves).

From the handover to "mission done": hold control with a straight path, make the subareas
from the detection, plan the way to each line (one query at a time, retried once, else the
subarea is skipped), keep enough path queued ahead of the vehicle for the query in flight,
take control back from the frontseat's idle circle, and say when every subarea is flown.
The service around it only subscribes, publishes, queries and saves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import structlog

from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport, DetectRequest
from schemas.frontseat import FrontseatCommand, FrontseatEvent, FrontseatStatus, Mode
from schemas.mission import MissionCheckpoint, MissionStatus, Phase, SubareaState
from schemas.nav import NavState
from schemas.planning import (
    FollowPath,
    Obstacle,
    PathProgress,
    PlanReply,
    PlanRequest,
    Pose,
    Route,
    VehicleLimits,
)
from services.mission_handler.ordering import order
from services.mission_handler.params import HandlerParams
from services.mission_handler.subareas import densify, inspection, line_heading, subareas

PLAN_OVERHEAD_S = 1.5  # wall, on top of a query's budget: smoothing, workers, messages
HOLD_SLACK_S = 20.0  # mission: a hold longer than needed by this much is cut
MIN_HOLD_M = 20.0
BATHYMETRY_WAIT_S = 1.0  # wall: published just before the report, on another key
KEEP_AHEAD_WAIT_S = 0.5  # wall, between looks at the path ahead while detection runs
EXTEND_MARGIN_S = 10.0  # mission: a late query gets a circle when less than this is ahead
PLANS_REMEMBERED = 5  # holds are sized for the slowest of the latest queries
FINAL_APPROACH_S = 8.0  # mission: this close to the end of the last path (the follower
# calls a path done up to its acceptance radius before the end), "done" is near
LOST_CONTROL = ("deadline_missed", "setpoint_timeout")
# Control is asked back only while the follower is heard on a path of ours: its setpoints are
# what take control, so a request without them would only be granted and lost again.
FOLLOWER_FRESH_S = 3.0  # mission: its progress is this recent
CONTROL_RETRY_S = 5.0  # mission: a request not answered by control is repeated after this,
CONTROL_RETRY_MAX_S = 60.0  # doubled each time up to this
# A follower idle this long (mission s) after a path was sent that it never finished has lost
# its queue: it was restarted. The lockstep keeps it within a step of the navigation, so a
# path it was sent has long arrived by then.
FOLLOWER_FORGOT_S = 5.0
# A follower still heard on a path that our last replacement took away, this long after it
# (mission s, and wall s: a hop on a loaded host), never got the replacement: it was cut off
# from the bus meanwhile (stopped past its session's lease, and so its messages were lost).
FOLLOWER_MISSED_WALL_S = 2.0
# Asking the planner again cannot help with these.
FINAL_PLAN_FAILURES = ("invalid_request", "goal_invalid")


# A query that finds no planner (or detector) is asked again after this, doubled each time:
ABSENT_RETRY_S = 0.5  # mission s
ABSENT_RETRY_MAX_S = 8.0


@dataclass
class Absent:
    """A service a query found not there (being restarted, say): since when, and when to
    ask again."""

    since_t: float
    retry_t: float
    wait_s: float = ABSENT_RETRY_S

    def again(self, t_s: float) -> float:
        """Ask again later; the wait until then (mission s)."""
        wait = self.wait_s
        self.retry_t = t_s + wait
        self.wait_s = min(2.0 * wait, ABSENT_RETRY_MAX_S)
        return wait


# -- what the core is told ------------------------------------------------------------------


@dataclass(frozen=True)
class Now:
    """The moment of an input: mission time, what computing costs the mission (mission s per
    wall s while a plan or a detection runs: the clock's compute speed), the newest
    navigation and frontseat status heard, and a wall reading (s)."""

    t_s: float
    compute_speed: float = 1.0
    nav: NavState | None = None
    frontseat: FrontseatStatus | None = None
    wall_s: float = 0.0


# -- what the core asks for -----------------------------------------------------------------


@dataclass(frozen=True)
class SendPath:
    message: FollowPath


@dataclass(frozen=True)
class SendCommand:
    message: FrontseatCommand


@dataclass(frozen=True)
class AskPlanner:
    request: PlanRequest


@dataclass(frozen=True)
class AskDetector:
    request: DetectRequest


@dataclass(frozen=True)
class SaveCheckpoint:
    state: MissionCheckpoint


Action = SendPath | SendCommand | AskPlanner | AskDetector | SaveCheckpoint


@dataclass(frozen=True)
class SentPath:
    """A path handed to the follower, as the handler remembers it."""

    path_id: str
    length_m: float
    kind: str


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


class MissionCore:
    """Feed it with the `on_*` methods; each returns the actions to carry out, in order."""

    def __init__(self, params: HandlerParams, state: MissionCheckpoint | None = None,
                 log: Any = None) -> None:
        self.params = params
        self.spec = params.mission
        self.state = state or MissionCheckpoint()
        self.log = log or structlog.get_logger("mission")
        self.phase = Phase.DONE if self.state.mission_done else Phase.WAITING
        self.planning: str | None = None  # the subarea whose paths are being planned
        self.tail: Pose | None = None  # where the last path sent to the follower ends
        self.tail_at_handover: Pose | None = None  # the vehicle, as the handover event says
        self.sent: list[SentPath] = []
        self.last_points: np.ndarray | None = None  # of the last path sent
        self.progress_id: str | None = None
        self.progress_along = 0.0
        self.progress_t_s: float | None = None  # mission time of the follower's last word
        self._sent_t_s: float | None = None  # mission time the last path was sent
        self._sent_wall_s = 0.0  # and the wall time
        self._follower_epoch: str | None = None  # the follower's, as last heard
        self.want_control: str | None = None  # why control is to be asked back (None: it is not)
        self._control_asked_t: float | None = None  # mission s of the last request...
        self._control_retry_s = CONTROL_RETRY_S  # ...and the wait before the next
        self.done_paths: set[str] = set()
        self.lost = False  # the frontseat fell back to its idle circle...
        self.lost_at_s: float | None = None  # ...at this mission time...
        self.lost_why = ""  # ...for this reason (or the follower lost its paths)
        self.resuming = self.state.handover_t_s is not None and not self.state.mission_done
        self.report: DetectionReport | None = self.state.detection
        self.bathymetry: BathymetryModel | None = None
        self.report_wall_s: float | None = None
        self.job: Job | None = None
        self.seq = 0
        self._last_planning_s = 0.0
        self.plan_walls: list[float] = []  # wall s from asking to the answer, the latest last
        self._waited_from = math.inf  # wall s: since when the detection is waited for
        # Detection again after each pass flown: (during, label) wanted, and the label asked.
        self.detect_wanted: list[tuple[str, str]] = []
        self.detect_asked: tuple[str, str] | None = None  # (during, label) in flight
        self.detector_absent: Absent | None = None
        self._bathymetry_until = -math.inf  # wall s: no query before, without bathymetry
        self._out: list[Action] = []
        if self.resuming:
            self.state.restarts += 1
            self.log.info("resuming", done=sum(s.status == "done" for s in self.state.subareas),
                          restarts=self.state.restarts)

    # -- inputs -------------------------------------------------------------------------------

    def on_event(self, ev: FrontseatEvent, now: Now) -> list[Action]:
        if ev.kind == "handover" and self.state.handover_t_s is None:
            self.log.info("handover", t_s=ev.t_s, deadline_s=ev.deadline_s)
            if ev.north_m is not None and ev.east_m is not None and ev.heading_rad is not None:
                self.tail_at_handover = Pose(north_m=ev.north_m, east_m=ev.east_m,
                                             depth_m=self.spec.survey.depth,
                                             heading_rad=ev.heading_rad % (2 * math.pi))
            self.state.handover_t_s = ev.t_s
            self._save()
            self.phase = Phase.HANDOVER
        elif ev.kind in LOST_CONTROL and self.state.handover_t_s is not None:
            self.log.warning("control_lost", kind=ev.kind, t_s=ev.t_s)
            self.lost = True
            self.lost_at_s = ev.t_s
            self.lost_why = "the frontseat took control"
        return self._advance(now)

    def on_detection(self, report: DetectionReport, now: Now) -> list[Action]:
        """A report, from the bus or as the answer to a DETECT query: the first makes the
        subareas; a later one adds an inspection for each target not seen before."""
        if self.report is None or report.seq > self.report.seq:
            self.report = report
            self.report_wall_s = now.wall_s
            self.log.info("detection_received", seq=report.seq, during=report.during,
                          targets=len(report.targets), new=report.new_ids,
                          gaps=len(report.gaps), detect_s=report.detect_s)
            if self.state.detection is not None:  # the subareas are made: this is an update
                self.state.detection = report
                self._add_inspections(report)
                self._save()
        return self._advance(now)

    def on_detect_answered(self, report: DetectionReport | None, reason: str,
                           now: Now) -> list[Action]:
        """The DETECT query came back: with a report, or failed (`reason`). No detector
        there: asked again with back-off, up to `service_wait_s`; then, or on any other
        failure, the mission goes on with what it has, and says what it missed."""
        asked, self.detect_asked = self.detect_asked, None
        if report is not None:
            self.detector_absent = None
            return self.on_detection(report, now)
        during, label = asked or ("fill", "?")
        if reason.startswith("no_queryable"):
            self.detector_absent, waited, retry_in = self._absent(self.detector_absent, now)
            if retry_in is not None:
                self.detect_wanted.append((during, label))
                self.log.warning("detector_absent", label=label, waited_s=round(waited, 1),
                                 retry_in_s=retry_in)
                return self._advance(now)
            reason = f"no detector for {waited:.0f} s"
        self.detector_absent = None
        self.log.warning("detect_failed", label=label, reason=reason)
        self.state.unfinished.append(f"the detection after {label} failed ({reason}): a "
                                     f"target it would have shown is not inspected"[:300])
        self._save()
        return self._advance(now)

    def on_bathymetry(self, model: BathymetryModel, now: Now) -> list[Action]:
        self.bathymetry = model
        return self._advance(now)

    def on_progress(self, pr: PathProgress, now: Now) -> list[Action]:
        self.progress_id, self.progress_along = pr.path_id, pr.along_m
        self.progress_t_s = pr.t_s
        new = set(pr.done) - self.done_paths
        if new:
            self.done_paths |= new
            self._mark_done()
        self._check_follower(pr, now)
        return self._advance(now)

    def _check_follower(self, pr: PathProgress, now: Now) -> None:
        """A restarted follower has lost its queue: the vehicle is taken back as after a loss
        of control, from where it is, with a fresh hold and the subareas planned again. It is
        known by a new epoch in its progress; from a follower that says none, by having
        nothing to fly long after paths were sent that it never finished. A follower still on
        a path that was replaced long ago missed the replacement: the same."""
        if (pr.path_id is not None and self._sent_t_s is not None
                and pr.path_id not in {s.path_id for s in self.sent}
                and pr.t_s >= self._sent_t_s + FOLLOWER_FORGOT_S
                and now.wall_s >= self._sent_wall_s + FOLLOWER_MISSED_WALL_S
                and not (self.lost or self.state.mission_done)):
            self.log.warning("follower_missed_paths", flying=pr.path_id,
                             sent=[x.path_id for x in self.sent][:5], t_s=pr.t_s)
            self.lost = True
            self.lost_at_s = pr.t_s
            # Still taking control back: the reason for that stands.
            self.lost_why = self.want_control or "the follower missed the paths sent"
            return
        if pr.epoch:
            before, self._follower_epoch = self._follower_epoch, pr.epoch
            if before is None or before == pr.epoch:
                return
        elif pr.path_id is not None or pr.queued or self._sent_t_s is None \
                or pr.t_s < self._sent_t_s + FOLLOWER_FORGOT_S:
            return
        if self.lost or self.state.mission_done or self.state.handover_t_s is None:
            return
        missing = [s.path_id for s in self.sent if s.path_id not in self.done_paths]
        if missing:
            self.log.warning("follower_lost_paths", paths=missing[:5], t_s=pr.t_s)
            self.lost = True
            self.lost_at_s = pr.t_s
            self.lost_why = "the follower lost its paths"

    def on_plan_reply(self, reply: PlanReply, now: Now) -> list[Action]:
        job = self.job
        if job is None or reply.request_id != job.asked:
            return self._advance(now)  # an answer to a question no longer asked
        job.asked = None
        job.absent = None
        self._measured(job, now)
        sub = job.sub
        self._last_planning_s = reply.planning_s
        self.log.info("plan_ok", label=sub.label, stage=reply.stage,
                      length_m=round(reply.length_m, 1), planning_s=round(reply.planning_s, 3))
        transit_id = self._next_id(sub.label, "transit")
        if self.lost:
            # Taken back: this subarea is planned again from where the vehicle is.
            self.job = None
            return self._advance(now)
        transit = reply.path.model_copy(update={"path_id": transit_id})
        self._send_line(job, transit, now)
        return self._advance(now)

    def on_plan_failed(self, request_id: str, reason: str, detail: str,
                       now: Now) -> list[Action]:
        job = self.job
        if job is None or request_id != job.asked:
            return self._advance(now)
        job.asked = None
        self._measured(job, now)
        if reason == "no_queryable":
            # No planner there (restarting, say): ask again with back-off, for a while.
            job.absent, waited, retry_in = self._absent(job.absent, now)
            if retry_in is not None:
                self.log.warning("planner_absent", label=job.sub.label,
                                 waited_s=round(waited, 1), retry_in_s=retry_in)
                return self._advance(now)
            job.reason = (f"planner: not there for {waited:.0f} s of mission time "
                          f"(the limit: {self.params.service_wait_s:g} s)")
            self.log.warning("plan_failed", label=job.sub.label, reason="no_planner",
                             waited_s=round(waited, 1))
            self._skip(job)
            return self._advance(now)
        job.absent = None
        job.reason = f"planner: {reason}: {detail}"[:500]
        self.log.warning("plan_failed", label=job.sub.label, attempt=job.attempt,
                         reason=reason, detail=detail[:200])
        if reason in FINAL_PLAN_FAILURES or job.attempt >= 2:
            self._skip(job)
        else:
            job.attempt += 1
        return self._advance(now)

    def _absent(self, absent: Absent | None, now: Now) -> tuple[Absent, float, float | None]:
        """A query found nobody: the absence (since the first), how long it has lasted, and
        the wait before asking again; None once it has lasted `service_wait_s`."""
        absent = absent or Absent(since_t=now.t_s, retry_t=now.t_s)
        waited = now.t_s - absent.since_t
        if waited >= self.params.service_wait_s:
            return absent, waited, None
        return absent, waited, absent.again(now.t_s)

    def on_tick(self, now: Now) -> list[Action]:
        """Now and then (the service: ten times a wall second): for what waits on wall time
        or on navigation."""
        return self._advance(now)

    # -- what the mission does next -----------------------------------------------------------

    def _advance(self, now: Now) -> list[Action]:
        self._step(now)
        out, self._out = self._out, []
        return out

    def _step(self, now: Now) -> None:
        state = self.state
        if state.mission_done or state.handover_t_s is None:
            return
        self._ask_control(now)
        if self.resuming:
            if now.nav is None:
                return
            self.resuming = False
            self._take_back("restarted", now)
            self._waited_from = now.wall_s
            # The bathymetry is retained on the bus, on its way: the first query waits for it
            # as a fresh mission does.
            self._bathymetry_until = now.wall_s + BATHYMETRY_WAIT_S
        elif self.tail is None:  # the handover's first hold is not sent yet
            if self.tail_at_handover is not None:
                # From where the frontseat says the vehicle was: the same at any speed.
                self.tail = self.tail_at_handover
            elif now.nav is not None:
                nav = now.nav
                self.tail = Pose(north_m=nav.north_m, east_m=nav.east_m,
                                 depth_m=self.spec.survey.depth, heading_rad=nav.heading_rad)
            else:
                return
            self._hold(self.params.first_plan_s * now.compute_speed, now, mode="replace")
            self._waited_from = now.wall_s
        if not state.subareas and state.detection is None:
            if not self._make_subareas(now):
                waited = now.t_s - state.handover_t_s
                if self.report is None and waited > self.params.report_wait_s:
                    self._no_detection(now, waited)
                    return
                # Control is held while the detector works: the path ahead is kept as long as
                # a query needs, looked at every half wall second of the wait.
                if self.report is None and now.wall_s - self._waited_from >= KEEP_AHEAD_WAIT_S:
                    self._keep_ahead(now)
                    self._waited_from = now.wall_s
                return
        if self.phase in (Phase.WAITING, Phase.HANDOVER):
            self.phase = Phase.PLANNING
        self._ask_detector(now)
        if self.bathymetry is None and now.wall_s < self._bathymetry_until and not self.lost:
            return
        while True:
            if self.job is not None and self.job.asked is not None:
                self._extend_hold(now)
                return  # waiting for the planner
            if self.lost and self.job is not None and self.job.asked is None:
                self.job = None  # taken back first: planned again from where the vehicle is
            if self.job is not None and self.job.absent is not None \
                    and now.t_s < self.job.absent.retry_t:
                self._keep_ahead(now)
                return  # no planner at the last ask: asked again after the back-off
            if self.lost and self.job is None:
                if now.nav is None:
                    return
                self._take_back(self.lost_why, now)
                continue
            if self.job is None:
                pending = [s for s in state.subareas if s.status == "pending"]
                if not pending:
                    break
                self._start(pending[0])
            self._plan_next(now)
        if any(s.status == "planned" for s in state.subareas):
            return  # all planned: wait until they are flown
        if self.detect_wanted or self.detect_asked is not None:
            return  # the last pass may have shown a target: wait for the detector's word
        self._mission_done(now)

    def _ask_detector(self, now: Now) -> None:
        """Ask for one detection over the passes flown since the last (one query at a time;
        the newest pass covers the older ones)."""
        if not self.detect_wanted or self.detect_asked is not None:
            return
        if self.detector_absent is not None and now.t_s < self.detector_absent.retry_t:
            return
        kinds = {during for during, _ in self.detect_wanted}
        during = "fill" if "fill" in kinds else "inspection"
        label = self.detect_wanted[-1][1]
        self.detect_wanted.clear()
        self.detect_asked = (during, label)
        self._out.append(AskDetector(DetectRequest(t_s=now.t_s, during=during, label=label)))

    def _no_detection(self, now: Now, waited_s: float) -> None:
        """The survey's detection never came: the handler has no soundings to find targets
        or gaps with, so it says so and hands the vehicle back."""
        why = (f"no detection within {waited_s:.0f} s of the handover (the limit: "
               f"{self.params.report_wait_s:g} s): the detector did not report, and the handler "
               f"has no soundings to find targets or gaps with; nothing was inspected or filled")
        self.log.error("no_detection", waited_s=round(waited_s, 1))
        self.state.unfinished.append(why)
        self._mission_done(now)

    def _add_inspections(self, report: DetectionReport) -> None:
        """An inspection pass for each target no subarea has inspected or will (never one
        twice), flown next: the vehicle is near where it was found."""
        subs = self.state.subareas
        # Pieces of one object, merged: its target is inspected if a pass of any of them has
        # begun (being planned, flown or done); else every pass not begun, each made from a
        # piece's box, gives way to one made from the whole target's.
        joined = report.merged
        begun = self.job.sub if self.job else None

        def group(ref_id: int) -> int:
            return joined.get(ref_id, ref_id)

        merged = set(joined) | set(joined.values())
        covered = {group(s.ref_id) for s in subs if s.kind == "inspect" and s.ref_id in merged
                   and (s is begun or s.status != "pending")}
        for k in [k for k, s in enumerate(subs) if s.kind == "inspect" and s is not begun
                  and s.status == "pending" and s.ref_id in merged][::-1]:
            self.log.info("target_merged", id=subs[k].ref_id, into=group(subs[k].ref_id),
                          inspected=group(subs[k].ref_id) in covered)
            del subs[k]
        known = {group(s.ref_id) for s in subs if s.kind == "inspect"}
        fresh = [t for t in report.targets if t.id not in known]
        if not fresh:
            return
        at = next((k for k, s in enumerate(subs) if s.status == "pending"), len(subs))
        for t in fresh:
            sub = inspection(t, self.spec)
            subs.insert(at, SubareaState(label=sub.label, kind=sub.kind, ref_id=sub.ref_id,
                                         lines=list(sub.lines)))
            at += 1
            self.log.info("target_new", id=t.id, found_in=t.found_in, t_s=t.found_t_s,
                          center_m=[round(c, 1) for c in t.center_m])

    def _make_subareas(self, now: Now) -> bool:
        report = self.report
        if report is None:
            return False
        if self.bathymetry is None and self.report_wall_s is not None \
                and now.wall_s - self.report_wall_s < BATHYMETRY_WAIT_S:
            return False
        self.state.detection = report
        found = subareas(report.targets, report.gaps, self.spec, self.bathymetry)
        here = self.tail
        start = (here.north_m, here.east_m, here.depth_m) if here else found[0].entry if found \
            else (0.0, 0.0, 0.0)
        tour = order(start, found, climb_slope=self.limits().max_vertical_speed_mps
                     / self.spec.vehicle.speed)
        self.state.subareas = [
            SubareaState(label=s.label, kind=s.kind, ref_id=s.ref_id, lines=list(s.lines))
            for s in tour]
        self.log.info("subareas", order=[s.label for s in tour])
        self._save()
        return True

    def _start(self, sub: SubareaState) -> None:
        self.job = Job(sub)
        self.planning = sub.label
        self.phase = Phase.INSPECTING if sub.kind == "inspect" else Phase.FILLING

    def _plan_next(self, now: Now) -> None:
        """Ask for the way to the job's next line, or send it at once when the vehicle's path
        already ends there; finish the job after its last line."""
        job = self.job
        assert job is not None
        sub = job.sub
        while job.line < len(sub.lines):
            a, b = sub.lines[job.line]
            goal = Pose(north_m=a[0], east_m=a[1], depth_m=a[2],
                        heading_rad=line_heading((a, b)))
            self._keep_ahead(now)
            start = self.tail
            assert start is not None
            if math.dist((start.north_m, start.east_m, start.depth_m), a) < 1.0:
                if self.lost:
                    self.job = None  # taken back: planned again from where the vehicle is
                    return
                self._send_line(job, None, now)
                continue
            request = PlanRequest(
                request_id=self._next_id(sub.label, f"q{job.line}.{job.attempt}"), start=start,
                goal=goal, limits=self.limits(), budget_s=self.params.plan_budget_s * job.attempt,
                seed=self.seq, bathymetry=self.bathymetry, obstacles=self.obstacles())
            job.asked = request.request_id
            job.asked_wall_s = now.wall_s
            self._out.append(AskPlanner(request))
            return
        sub.status = "planned"
        sub.path_ids = job.path_ids
        self.job = None
        self.planning = None
        self._save()
        self._mark_done()

    def _send_line(self, job: Job, transit: Route | None, now: Now) -> None:
        sub = job.sub
        a, b = sub.lines[job.line]
        if transit is not None:
            job.path_ids.append(self._send(transit, "transit", sub, now))
        line = Route(path_id=self._next_id(sub.label, "line"), points=densify(a, b),
                     speed_mps=self.spec.vehicle.speed)
        job.path_ids.append(self._send(line, sub.kind, sub, now))
        job.line += 1
        job.attempt = 1

    def _skip(self, job: Job) -> None:
        sub = job.sub
        sub.status, sub.reason = "skipped", job.reason
        self.job = None
        self.planning = None
        self._save()
        # Lines already sent stay queued: they are flyable, and the tail is theirs.
        self.log.warning("subarea_skipped", label=sub.label, reason=sub.reason,
                         lines_sent=job.line)

    def _mission_done(self, now: Now) -> None:
        self._out.append(SendCommand(FrontseatCommand(t_s=now.t_s, kind="mission_done",
                                                      reason=self.summary()[:500])))
        self.state.mission_done = True
        self._save()
        self.phase = Phase.DONE
        self.planning = None
        self.log.info("mission_done", summary=self.summary())

    # -- keeping control ------------------------------------------------------------------------

    def _send(self, path: Route, kind: str, sub: SubareaState | None, now: Now,
              mode: str = "append") -> str:
        planning_s = self._last_planning_s if kind == "transit" else 0.0
        self._out.append(SendPath(FollowPath(
            t_s=now.t_s, path=path, mode=mode, label=sub.label if sub else "hold", kind=kind,
            ref_id=sub.ref_id if sub else None, planning_s=planning_s)))
        if mode == "replace":
            self.sent.clear()
        self.sent.append(SentPath(path.path_id, path.length_m, kind))
        self.last_points = path.points
        self._sent_t_s = now.t_s
        self._sent_wall_s = now.wall_s
        end, prev = path.points[-1], path.points[-2]
        self.tail = Pose(north_m=float(end[0]), east_m=float(end[1]), depth_m=float(end[2]),
                         heading_rad=math.atan2(end[1] - prev[1], end[0] - prev[0]) % (2 * math.pi))
        self._last_planning_s = 0.0
        return path.path_id

    def awaiting_computation(self) -> bool:
        """Waiting on the backseat's computing (the detection after the handover, or a plan),
        or about to decide that the mission is done: the service says so, and a simulated
        clock runs at the computer's speed meanwhile, so the decision costs the mission what
        it would in the water."""
        if self.state.handover_t_s is None or self.state.mission_done:
            return False
        if not self.state.subareas or (self.job is not None and (
                self.job.asked is not None or self.job.absent is not None)):
            return True
        if self.detect_asked is not None:
            return True
        all_planned = all(s.status != "pending" for s in self.state.subareas)
        return all_planned and self.job is None and self.queued_ahead_s() < FINAL_APPROACH_S

    def queued_ahead_s(self) -> float:
        """Mission seconds of path the follower has before it runs dry."""
        ids = [s.path_id for s in self.sent]
        if self.progress_id in ids:
            i = ids.index(self.progress_id)
            metres = (self.sent[i].length_m - self.progress_along
                      + sum(s.length_m for s in self.sent[i + 1:]))
        else:
            metres = sum(s.length_m for s in self.sent if s.path_id not in self.done_paths)
        return metres / self.spec.vehicle.speed

    def planning_mission_s(self, compute_speed: float) -> float:
        """Mission seconds one query may take: its budget, the smoothing and the messages, or
        the slowest of the latest queries if longer, at what computing costs the mission
        (planning takes wall time)."""
        expected = self.params.plan_budget_s + PLAN_OVERHEAD_S
        return max([expected, *self.plan_walls]) * compute_speed

    def _measured(self, job: Job, now: Now) -> None:
        self.plan_walls = [*self.plan_walls, max(now.wall_s - job.asked_wall_s, 0.0)][
            -PLANS_REMEMBERED:]

    def _extend_hold(self, now: Now) -> None:
        """A query is taking long and the path ahead runs short: add a circle that starts
        and ends at the tail, heading as it heads, so that the plan asked from there still
        starts where the path ends."""
        job = self.job
        if self.tail is None or self.lost or job is None:
            return
        expected_wall = self.planning_mission_s(1.0)
        if now.wall_s - job.asked_wall_s < 0.9 * expected_wall:
            return  # not late yet: the path ahead was sized for it
        if self.queued_ahead_s() >= expected_wall * now.compute_speed + EXTEND_MARGIN_S:
            return
        t = self.tail
        r = 2.0 * self.spec.vehicle.min_turn_radius
        cn, ce = t.north_m - r * math.sin(t.heading_rad), t.east_m + r * math.cos(t.heading_rad)
        start = math.atan2(t.east_m - ce, t.north_m - cn)
        turn = np.linspace(0.0, 2 * math.pi, max(int(2 * math.pi * r), 16) + 1)
        points = np.column_stack([cn + r * np.cos(start + turn), ce + r * np.sin(start + turn),
                                  np.full(turn.size, t.depth_m)])
        points[-1] = (t.north_m, t.east_m, t.depth_m)
        circle = Route(path_id=self._next_id("hold", "circle"), points=points,
                       speed_mps=self.spec.vehicle.speed)
        self._send(circle, "hold", None, now)
        self.tail = t  # round and back: the tail is where it was, as it was
        self.log.info("hold_extended", circle_m=round(circle.length_m, 1),
                      waited_s=round(now.wall_s - job.asked_wall_s, 2),
                      ahead_s=round(self.queued_ahead_s(), 1))

    def _keep_ahead(self, now: Now) -> None:
        """Before a query, make the path queued ahead of the vehicle last about as long as
        the query may take: extend the tail straight on when it is shorter, and when the
        vehicle is on a hold path that runs on far longer, cut it there, so the plan starts
        where the vehicle will be when it comes and not at the far end of the hold."""
        if self.tail is None or self.lost:
            return  # lost: the take-back replaces the path from where the vehicle is
        need_s = self.planning_mission_s(now.compute_speed)
        ahead_s = self.queued_ahead_s()
        if ahead_s < need_s:
            self._hold(need_s - ahead_s, now)
            return
        last = self.sent[-1]
        on_it = self.progress_id == last.path_id
        if last.kind == "hold" and on_it and ahead_s > need_s + HOLD_SLACK_S:
            along = self.progress_along
            points = self.last_points
            assert points is not None
            keep = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1).cumsum()
            cut = int(np.searchsorted(keep, along + need_s * self.spec.vehicle.speed)) + 1
            first = int(np.searchsorted(keep, max(along - 2.0, 0.0)))
            if cut - first >= 2:
                short = Route(path_id=self._next_id("hold", "line"),
                              points=points[first:cut + 1], speed_mps=self.spec.vehicle.speed)
                self._send(short, "hold", None, now, mode="replace")
                self.log.info("hold_cut", length_m=round(short.length_m, 1),
                              was_m=round(last.length_m, 1))

    def _hold(self, mission_s: float, now: Now, mode: str = "append") -> None:
        """A straight path on from the tail, at its depth, `mission_s` long (20 m at least)."""
        t = self.tail
        assert t is not None
        length = max(self.spec.vehicle.speed * mission_s, MIN_HOLD_M)
        a = (t.north_m, t.east_m, t.depth_m)
        b = (t.north_m + length * math.cos(t.heading_rad),
             t.east_m + length * math.sin(t.heading_rad), t.depth_m)
        path = Route(path_id=self._next_id("hold", "line"), points=densify(a, b, 2.0),
                     speed_mps=self.spec.vehicle.speed)
        self._send(path, "hold", None, now, mode=mode)
        self.log.info("hold", length_m=round(length, 1), mode=mode)

    def _take_back(self, why: str, now: Now) -> None:
        """After the frontseat took control (or a restart): plan on from the vehicle."""
        self.lost = False
        nav = now.nav
        assert nav is not None
        for s in self.state.subareas:
            if s.status == "planned" and not self._flown(s):
                s.status = "pending"  # its paths are about to be replaced
        self.tail = Pose(north_m=nav.north_m, east_m=nav.east_m, depth_m=nav.depth_m,
                         heading_rad=nav.heading_rad)
        self._hold(self.planning_mission_s(now.compute_speed), now, mode="replace")
        self.want_control = why
        self._control_asked_t = None
        self._control_retry_s = CONTROL_RETRY_S
        self._ask_control(now)
        self._save()

    def _ask_control(self, now: Now) -> None:
        """Ask the frontseat for control while it is wanted, once the follower is heard on
        a path sent since; again after a back-off while the frontseat does not give it."""
        why = self.want_control
        if why is None:
            return
        fs = now.frontseat
        # The frontseat says the event before its status: only a status newer than the loss
        # can say that control is already back.
        if fs is not None and (fs.mode in (Mode.SURFACE, Mode.ENDED) or (
                fs.mode is Mode.BACKSEAT and (self.lost_at_s is None or fs.t_s > self.lost_at_s))):
            self.want_control = None
            return
        if not self.follower_ready(now):
            return
        last = self._control_asked_t
        if last is not None:
            if now.t_s - last < self._control_retry_s:
                return
            self._control_retry_s = min(2.0 * self._control_retry_s, CONTROL_RETRY_MAX_S)
        self._control_asked_t = now.t_s
        self._out.append(SendCommand(FrontseatCommand(t_s=now.t_s, kind="request_control",
                                                      reason=why)))
        self.log.info("control_requested", reason=why, again=last is not None)

    def follower_ready(self, now: Now) -> bool:
        """The follower is heard lately, and on (or queued with) a path this handler sent."""
        if self.progress_t_s is None or now.t_s - self.progress_t_s > FOLLOWER_FRESH_S:
            return False
        return self.progress_id in {s.path_id for s in self.sent}

    # -- what the handler tells -----------------------------------------------------------------

    def status(self, t_s: float, detail: str = "") -> MissionStatus:
        subs = self.state.subareas
        flying = self.flying()
        phase = self.phase
        if phase in (Phase.PLANNING, Phase.INSPECTING, Phase.FILLING):
            # The phase is what the vehicle is doing; planning runs ahead of it.
            phase = (Phase.PLANNING if flying is None else
                     Phase.INSPECTING if flying.kind == "inspect" else Phase.FILLING)
        return MissionStatus(
            t_s=t_s, phase=phase, subareas_total=len(subs),
            subareas_done=sum(s.status == "done" for s in subs),
            subareas_skipped=sum(s.status == "skipped" for s in subs),
            current=flying.label if flying else None, planning=self.planning,
            detail=detail[:500], unfinished=list(self.state.unfinished))

    def flying(self) -> SubareaState | None:
        """The subarea whose path the follower is on (None: a hold path, or nothing yet)."""
        if self.progress_id is None:
            return None
        label = self.progress_id.partition("/")[0]  # path ids are label/what/seq
        return next((s for s in self.state.subareas if s.label == label), None)

    def summary(self) -> str:
        subs = self.state.subareas
        done = sum(s.status == "done" for s in subs)
        skipped = [f"{s.label} ({s.reason})" for s in subs if s.status == "skipped"]
        text = f"{done} of {len(subs)} subareas done"
        text += f"; skipped: {', '.join(skipped)}" if skipped else ""
        return text + "".join(f"; {u}" for u in self.state.unfinished)

    def limits(self) -> VehicleLimits:
        """What the planner is asked to keep: the vehicle's, with room for tracking."""
        v, p = self.spec.vehicle, self.params
        return VehicleLimits(speed_mps=v.speed,
                             min_turn_radius_m=v.min_turn_radius * p.turn_radius_factor,
                             max_vertical_speed_mps=v.max_vertical_speed * p.vertical_speed_factor,
                             min_altitude_m=v.min_altitude, max_depth_m=v.max_depth)

    def obstacles(self) -> list[Obstacle]:
        """Every target found, as a box inflated by the margin, from its top to its foot."""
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
                self.detect_wanted.append(("fill" if s.kind == "fill" else "inspection",
                                           s.label))
        if changed:
            self._save()

    def _next_id(self, label: str, what: str) -> str:
        self.seq += 1
        # After a restart the count starts again: the run number keeps ids apart from those
        # the follower already reported done.
        run = f"r{self.state.restarts}." if self.state.restarts else ""
        return f"{label}/{what}/{run}{self.seq}"

    def _save(self) -> None:
        self._out.append(SaveCheckpoint(self.state))
