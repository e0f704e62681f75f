"""The mission handler's decisions, with no bus: fed what the handler hears and the time, it
returns what to do (paths for the follower, frontseat commands, plan and detect queries,
saves). The service around it only subscribes, publishes, queries and saves.

From the handover to "mission done" the mission goes through explicit stages (stage.py);
each input updates the part it concerns, then the current stage's step runs, and the next's
while one hands over at once. The parts: the path kept ahead of the vehicle (path_ahead.py),
control kept or taken back (control.py), the follower watched (follower_watch.py), the plan
queries (plan_queue.py), the detect queries (detect_queue.py) and the subareas (tour.py).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import structlog

from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport, Relocation
from schemas.frontseat import FrontseatCommand, FrontseatEvent
from schemas.mission import MissionCheckpoint, MissionStatus, Phase
from schemas.planning import PathProgress, PlanReply, Pose
from services.mission_handler import stage
from services.mission_handler.actions import Action, AskDetector, Ids, Now, Outbox, SendCommand
from services.mission_handler.control import Control
from services.mission_handler.detect_queue import DetectQueue
from services.mission_handler.follower_watch import FollowerWatch
from services.mission_handler.params import HandlerParams
from services.mission_handler.path_ahead import PathAhead, handover_pose
from services.mission_handler.plan_queue import PlanQueue
from services.mission_handler.problem import limits
from services.mission_handler.relocation import Relocations
from services.mission_handler.stage import Stage
from services.mission_handler.survey_detection import SurveyDetection, no_detection
from services.mission_handler.tour import Tour

# This close to the end of the last path (the follower calls a path done up to its acceptance
# radius before the end), "done" is near: deciding it is the backseat computing.
FINAL_APPROACH_MISSION_S = 8.0
LOST_CONTROL = ("deadline_missed", "setpoint_timeout")


class MissionCore:
    """Feed it with the `on_*` methods; each returns the actions to carry out, in order."""

    def __init__(self, params: HandlerParams, state: MissionCheckpoint | None = None,
                 log: Any = None) -> None:
        self.params = params
        self.spec = params.mission
        self.state = state = state or MissionCheckpoint()
        self.log = log = log or structlog.get_logger("mission")
        self.out = Outbox(state)
        ids = Ids(state)
        self.follower = FollowerWatch(log)
        self.ahead = PathAhead(self.spec, self.follower, ids, self.out, log)
        self.tour = Tour(state, self.spec, log, follow_moves=params.relocate)
        self.control = Control(self.ahead, self.follower, self.tour, self.out, log)
        self.plans = PlanQueue(params, self.ahead, self.tour, ids, self.out, log)
        self.detects = DetectQueue(params.service_wait_s, log)
        self.sightings = Relocations(params, state, self.out, log)
        self.survey = SurveyDetection(state.detection)
        self.handover_pose: Pose | None = None  # the vehicle, as the handover event says
        self._steps: dict[Stage, Callable[[Now], Stage | None]] = {
            Stage.RESUMING: self._resume, Stage.HANDOVER: self._first_hold,
            Stage.DETECTING: self._await_detection, Stage.PLANNING: self._plan,
            Stage.FLYING: self._fly}
        self.stage = Stage.DONE if state.mission_done else Stage.WAITING
        if state.handover_t_s is not None and not state.mission_done:
            self.stage = Stage.RESUMING
            state.restarts += 1
            log.info("resuming", done=sum(s.status == "done" for s in state.subareas),
                     restarts=state.restarts)

    # -- inputs -------------------------------------------------------------------------------

    def on_event(self, ev: FrontseatEvent, now: Now) -> list[Action]:
        if ev.kind == "handover" and self.stage is Stage.WAITING:
            self.log.info("handover", t_s=ev.t_s, deadline_s=ev.deadline_s)
            self.handover_pose = handover_pose(ev, self.spec.survey.depth)
            self.state.handover_t_s = ev.t_s
            self.out.save()
            self._enter(Stage.HANDOVER)
        elif ev.kind in LOST_CONTROL and self.state.handover_t_s is not None:
            self.log.warning("control_lost", kind=ev.kind, t_s=ev.t_s)
            self.control.lose(ev.t_s, "the frontseat took control")
        return self._advance(now)

    def on_detection(self, report: DetectionReport, now: Now) -> list[Action]:
        """A report, from the bus or as the answer to a DETECT query: the first makes the
        subareas; a later one adds an inspection for each target not seen before, and for
        each whose pass did not run over it as now seen."""
        if self.survey.heard(report, now.wall_s):
            self.log.info("detection_received", seq=report.seq, during=report.during,
                          targets=len(report.targets), new=report.new_ids,
                          gaps=len(report.gaps), detect_s=report.detect_s)
            if self.state.detection is not None:  # the subareas are made: this is an update
                wholes = self.tour.update(report,
                                          begun=self.plans.job.sub if self.plans.job else None)
                t = self.ahead.tail
                if wholes and t is not None:
                    self.sightings.again(wholes, (t.north_m, t.east_m))
                self.out.save()
        return self._advance(now)

    def on_detect_answered(self, report: DetectionReport | None, reason: str,
                           now: Now) -> list[Action]:
        """The DETECT query came back: with a report, or failed (`reason`); a missing
        detector is asked again for a while, else the mission goes on with what it has and
        says what it missed."""
        if report is not None:
            self.detects.answered()
            return self.on_detection(report, now)
        missed = self.detects.failed(reason, now.t_s)
        if missed is not None:
            self.state.unfinished.append(missed)
            self.out.save()
        return self._advance(now)

    def on_bathymetry(self, model: BathymetryModel, now: Now) -> list[Action]:
        self.survey.bathymetry = model
        return self._advance(now)

    def on_progress(self, pr: PathProgress, now: Now) -> list[Action]:
        if self.follower.on_progress(pr):
            self._mark_done()
        state = self.state
        self.control.follower_heard(pr, now, watching=not (
            self.control.lost or state.mission_done) and state.handover_t_s is not None)
        return self._advance(now)

    def on_plan_reply(self, reply: PlanReply, now: Now) -> list[Action]:
        self.plans.answered(reply, now, lost=self.control.lost)
        return self._advance(now)

    def on_plan_failed(self, request_id: str, reason: str, detail: str,
                       now: Now) -> list[Action]:
        self.plans.failed(request_id, reason, detail, now)
        return self._advance(now)

    def on_relocated(self, target_id: int, found: Relocation | None, reason: str,
                     now: Now) -> list[Action]:
        """The detector's answer to where a target is now (None: the query failed)."""
        self.sightings.answered(target_id, found, reason, now)
        return self._advance(now)

    def on_tick(self, now: Now) -> list[Action]:
        """Now and then: for what waits on wall time or on navigation."""
        return self._advance(now)

    # -- the stages ---------------------------------------------------------------------------

    def _advance(self, now: Now) -> list[Action]:
        if self.stage not in (Stage.WAITING, Stage.DONE):
            self.sightings.predict(now.nav)
            self.control.ask(now)
            while self.stage in self._steps and (after := self._steps[self.stage](now)):
                self._enter(after)
        return self.out.take()

    def _enter(self, after: Stage) -> None:
        stage.check(self.stage, after)
        self.log.debug("stage", before=self.stage.value, after=after.value)
        self.stage = after

    def _resume(self, now: Now) -> Stage | None:
        if now.nav is None:
            return None
        self._take_back("restarted", now)
        self.survey.waiting_from(now.wall_s, resumed=True)
        made = self.state.subareas or self.state.detection is not None
        return Stage.PLANNING if made else Stage.DETECTING

    def _first_hold(self, now: Now) -> Stage | None:
        if not self.ahead.first_hold(self.handover_pose, now.nav, self.spec.survey.depth,
                                     self.params.first_plan_s * now.compute_speed, now):
            return None
        self.survey.waiting_from(now.wall_s)
        return Stage.DETECTING

    def _await_detection(self, now: Now) -> Stage | None:
        survey = self.survey
        if survey.ready(now.wall_s):
            self._make_subareas(survey.report, now)
            return Stage.PLANNING
        if survey.report is not None:
            return None  # the bathymetry may be a moment behind
        waited = now.t_s - (self.state.handover_t_s or 0.0)
        if waited > self.params.report_wait_s:
            self.log.error("no_detection", waited_s=round(waited, 1))
            self.state.unfinished.append(no_detection(waited, self.params.report_wait_s))
            self._mission_done(now)
            return Stage.DONE
        # Control is held while the detector works: the path ahead is kept as long as a query
        # needs.
        if survey.look_due(now.wall_s):
            self._keep_ahead(now)
        return None

    def _plan(self, now: Now) -> Stage | None:
        self._ask_detector(now)
        if self.survey.bathymetry_due(now.wall_s) and not self.control.lost:
            return None
        return Stage.FLYING if self._plan_pending(now) else None

    def _plan_pending(self, now: Now) -> bool:
        """Plan what is pending, a query at a time, taking control back first when it was
        lost; True once nothing is left to plan, False while waiting."""
        plans = self.plans
        while True:
            if plans.asked():
                if not self.control.lost:
                    assert plans.job is not None
                    self.ahead.extend(now.wall_s - plans.job.asked_wall_s,
                                      plans.expected_wall_s(), now)
                return False
            if self.control.lost:
                plans.drop()  # planned again from where the vehicle is
                if now.nav is None:
                    return False
                self._take_back(self.control.lost_why, now)
                continue
            if plans.backing_off(now.t_s):
                self._keep_ahead(now)
                return False  # no planner at the last ask: asked again after the back-off
            if plans.job is None:
                sub = self.tour.pending()
                if sub is None:
                    return True
                if self.sightings.waiting(sub, now):
                    self._keep_ahead(now)
                    return False  # its sighting says where the target is now
                self.sightings.aim(sub, self.survey.bathymetry)
                plans.start(sub)
            if plans.next(now, self.survey.bathymetry, self.state.detection):
                self._mark_done()

    def _fly(self, now: Now) -> Stage | None:
        self._ask_detector(now)
        if self.control.lost or self.tour.pending() is not None:
            return Stage.PLANNING
        if self.tour.any_planned() or self.detects.busy:
            return None  # flying them; the last pass may yet show a target
        self._mission_done(now)
        return Stage.DONE

    # -- what the stages do -------------------------------------------------------------------

    def _make_subareas(self, report: DetectionReport, now: Now) -> None:
        t = self.ahead.tail
        here = (t.north_m, t.east_m, t.depth_m) if t else None
        self.tour.make(report, self.survey.bathymetry, here, climb_slope=limits(
            self.params).max_vertical_speed_mps / self.spec.vehicle.speed)
        self.sightings.begin(now.nav)
        if here is not None:
            self.sightings.add_sightings(here[:2])
        self.out.save()

    def _keep_ahead(self, now: Now) -> None:
        if not self.control.lost:  # lost: the take-back replaces the path from the vehicle
            self.ahead.keep_ahead(self.plans.mission_s(now.compute_speed), now)

    def _take_back(self, why: str, now: Now) -> None:
        """After the frontseat took control (or a restart): plan on from the vehicle."""
        self.control.take_back(why, self.plans.mission_s(now.compute_speed), now)
        self.out.save()

    def _ask_detector(self, now: Now) -> None:
        request = self.detects.ask(now.t_s)
        if request is not None:
            self.out.put(AskDetector(self.sightings.detect_request(request)))

    def _mark_done(self) -> None:
        """Subareas flown are done, and the detector looks at each of their passes."""
        if finished := self.tour.mark_done(self.follower.done):
            # A sighting's soundings go into the detection after its pass, once the drift
            # they show files them back into the survey's frame.
            self.detects.after([s for s in finished if s.kind != "sight"])
            self.out.save()

    def _mission_done(self, now: Now) -> None:
        summary = self.tour.summary()
        self.out.put(SendCommand(FrontseatCommand(t_s=now.t_s, kind="mission_done",
                                                  reason=summary[:500])))
        self.state.mission_done = True
        self.out.save()
        self.log.info("mission_done", summary=summary)

    # -- what the handler tells ---------------------------------------------------------------

    def awaiting_computation(self) -> bool:
        """The backseat computing where the runtime's own lease (queries in flight, their
        handlers, worker pools) does not see all of it: the survey's detection awaited, a
        query from its asking to its answer taken in (the inbox's hops too), a missing
        service's back-off, the approach to "mission done"."""
        s, job = self.state, self.plans.job
        if s.handover_t_s is None or s.mission_done:
            return False
        if not s.subareas or self.plans.asked() or (job is not None and job.absent is not None):
            return True
        if self.detects.asked is not None or self.sightings.asked is not None:
            return True
        return self.tour.all_planned() and job is None \
            and self.ahead.ahead_s() < FINAL_APPROACH_MISSION_S

    @property
    def phase(self) -> Phase:
        flying = self.tour.flying(self.follower.path_id)
        return stage.phase(self.stage, flying.kind if flying else None)

    def status(self, t_s: float, detail: str = "") -> MissionStatus:
        return self.tour.status(t_s, self.phase, self.follower.path_id, self.plans.label,
                                detail)
