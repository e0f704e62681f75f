"""What `auv run` hears of a mission, and the report (design 4.3) made from it.

A bus client beside the services: it keeps the frontseat's events, the detection, every path
sent to the follower, and the coverage of the survey area by every sounding; at the end it
makes the mission report, with the track and the limits flown from the frontseat's own record.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass, field

from runtime.bus import Bus
from runtime.mission.configure import PRESENCE
from runtime.mission.coverage import CoverageGrid
from schemas.detection import DetectionReport
from schemas.frontseat import FrontseatEvent, FrontseatStatus, Mode
from schemas.mission import MissionStatus, Phase
from schemas.nav import DriftEstimate, NavState
from schemas.planning import FollowPath
from schemas.report import (
    Coverage,
    Drift,
    FlownLimits,
    Following,
    Handover,
    MissionReport,
    NavigationRecord,
    PlanEntry,
    ReportGap,
    ReportRelocation,
    ReportTarget,
    ServiceRestart,
    Timings,
)
from schemas.scenario import Scenario
from schemas.timeline import TimelineEntry
from schemas.topics import (
    DETECTION,
    DRIFT,
    FOLLOW_PATH,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    MISSION_STATUS,
    MULTIBEAM,
    NAV,
    PATH_PROGRESS,
)

FOLLOWING_SETTLE_M = 30.0  # cross-track counts from this far along each path


@dataclass
class MissionListener:
    bus: Bus
    scenario: Scenario
    events: list[FrontseatEvent] = field(default_factory=list)
    paths: list[FollowPath] = field(default_factory=list)
    detection: DetectionReport | None = None  # the latest report
    survey_detection: DetectionReport | None = None  # the survey's (its gaps are the mission's)
    _survey_heard_s: float | None = None  # wall (monotonic): survey_done heard...
    _report_heard_s: float | None = None  # ...and the survey's report
    status: FrontseatStatus | None = None
    mission: MissionStatus | None = None
    nav: NavState | None = None
    pings: int = 0
    cross_track: list[float] = field(default_factory=list)
    drift: DriftEstimate | None = None  # the backseat's latest, when its navigation drifts

    def __post_init__(self) -> None:
        ins = self.scenario.inspection
        area = self.scenario.survey.area
        self.coverage = CoverageGrid(area, ins.gap_cell, ins.min_soundings)
        self.survey_coverage = CoverageGrid(area, ins.gap_cell, ins.min_soundings)
        self.survey_end_s: float | None = None

    async def run(self) -> None:
        """Listen until cancelled."""
        subs = {
            "nav": self.bus.subscribe(NAV),
            "pings": self.bus.subscribe(MULTIBEAM),
            "events": self.bus.subscribe(FRONTSEAT_EVENT),
            "status": self.bus.subscribe(FRONTSEAT_STATUS),
            "detection": self.bus.subscribe(DETECTION),
            "paths": self.bus.subscribe(FOLLOW_PATH),
            "mission": self.bus.subscribe(MISSION_STATUS),
            "progress": self.bus.subscribe(PATH_PROGRESS),
            "drift": self.bus.subscribe(DRIFT),
        }
        # Announced once subscribed: the frontseat dives only after this.
        self.presence = self.bus.declare_presence(PRESENCE)
        async with asyncio.TaskGroup() as tg:
            tg.create_task(subs["nav"].feed(self._on_nav))
            tg.create_task(subs["pings"].feed(self._on_ping))
            tg.create_task(subs["events"].feed(self._on_event))
            tg.create_task(subs["status"].feed(lambda m: setattr(self, "status", m)))
            tg.create_task(subs["detection"].feed(self._on_detection))
            tg.create_task(subs["paths"].feed(self.paths.append))
            tg.create_task(subs["mission"].feed(lambda m: setattr(self, "mission", m)))
            tg.create_task(subs["progress"].feed(self._on_progress))
            tg.create_task(subs["drift"].feed(lambda m: setattr(self, "drift", m)))

    def _on_nav(self, nav: NavState) -> None:
        self.nav = nav  # for the progress line only: the track is the frontseat's record

    def _on_progress(self, pr) -> None:
        # Settled following only: the first stretch of a path is the vehicle joining it.
        if pr.path_id is not None and pr.along_m > FOLLOWING_SETTLE_M:
            self.cross_track.append(pr.cross_track_m)

    def _on_ping(self, ping) -> None:
        self.pings += 1
        self.coverage.add(ping.soundings)
        if self.survey_end_s is None or ping.t_s <= self.survey_end_s:
            self.survey_coverage.add(ping.soundings)

    def _on_detection(self, report: DetectionReport) -> None:
        if self.detection is None or report.seq >= self.detection.seq:
            self.detection = report
        if report.seq == 0 and self.survey_detection is None:
            self.survey_detection = report
            self._report_heard_s = time.monotonic()

    def _survey_to_report_s(self) -> float | None:
        if self._survey_heard_s is None or self._report_heard_s is None:
            return None
        return round(self._report_heard_s - self._survey_heard_s, 4)

    def _on_event(self, ev: FrontseatEvent) -> None:
        self.events.append(ev)
        if ev.kind == "survey_done":
            self.survey_end_s = ev.t_s
            self._survey_heard_s = time.monotonic()

    # -- the report -------------------------------------------------------------------------

    def _first(self, kind: str, after: float = -math.inf) -> FrontseatEvent | None:
        return next((e for e in self.events if e.kind == kind and e.t_s >= after), None)

    def timeline(self) -> list[TimelineEntry]:
        entries = [TimelineEntry(t=0.0, mode=Mode.DIVE, reason="mission start")]
        for e in self.events:
            if e.previous_mode is not None and e.mode is not entries[-1].mode:
                entries.append(TimelineEntry(t=round(e.t_s, 3), mode=e.mode, reason=e.reason))
        return entries

    def outcome(self) -> tuple[str, str]:
        """(result, reason): how the mission ended, in the report's words."""
        done = self._first("mission_done")
        timeout = self._first("mission_timeout")
        ended = (self.status is not None and self.status.mode is Mode.ENDED) or any(
            e.mode is Mode.ENDED for e in self.events)
        summary = self.mission.detail if self.mission else ""
        if done is not None and ended:
            said = (f"the backseat ended its mission at t = {done.t_s:.0f} s ({done.reason}) "
                    f"and the vehicle surfaced")
            ms = self.mission
            if ms is None or ms.phase is not Phase.DONE:
                return "partial", f"{said}; its last status was not heard"
            left = ms.subareas_total - ms.subareas_done
            if left:
                return "partial", (f"{said}: {left} of {ms.subareas_total} subareas not flown "
                                   f"({ms.subareas_skipped} skipped)")
            if ms.unfinished:
                return "partial", f"{said}: {'; '.join(ms.unfinished)}"
            return "completed", said
        if timeout is not None and timeout.previous_mode is Mode.LOITER:
            lost = [e for e in self.events if e.kind in ("deadline_missed", "setpoint_timeout")]
            why = lost[-1].reason if lost else "the backseat was not in control"
            return "loiter_timeout", (f"the frontseat was loitering ({why}) when the mission "
                                      f"timer ran out at t = {timeout.t_s:.0f} s")
        if timeout is not None:
            return "aborted", (f"the mission timer ran out at t = {timeout.t_s:.0f} s before the "
                               f"backseat was done {summary}".strip())
        where = f" at t = {self.nav.t_s:.0f} s in {self.status.mode.value}" if (
            self.nav and self.status) else ""
        return "aborted", f"the run was stopped before the vehicle was back on the surface{where}"

    def report(self, *, wall_s: float, speed: float,
               timeline: list[TimelineEntry] | None = None,
               trajectory: list | None = None, limits: FlownLimits | None = None,
               navigation: NavigationRecord | None = None,
               restarts: list[ServiceRestart] | None = None) -> MissionReport:
        """The report; the track, the navigation beside it and the limits flown are the
        frontseat's own record (`trajectory`, `navigation`, `limits`), never what was heard
        on the bus. The navigation record says whether the track is the truth."""
        result, reason = self.outcome()
        fs = self.scenario.frontseat
        survey_done = self._first("survey_done")
        survey_end = survey_done.t_s if survey_done else None
        granted = self._first("control_granted", after=survey_end or 0.0) if survey_end else None
        first_sp = granted.t_s if granted else None
        missed = self._first("deadline_missed") is not None
        handover = Handover(
            survey_end_t=survey_end, first_setpoint_t=first_sp, deadline=fs.handover_deadline,
            met=bool(first_sp is not None and survey_end is not None and not missed
                     and first_sp - survey_end <= fs.handover_deadline))
        det = self.detection
        targets = [ReportTarget(id=t.id, center=t.center_m, size=t.size_m,
                                yaw=round(math.degrees(t.yaw_rad) % 180.0, 2),
                                top_depth=t.top_depth_m, points=t.points,
                                found_t=round(t.found_t_s, 2), found_in=t.found_in,
                                relocation=self._relocation(t.id))
                   for t in (det.targets if det else [])]
        # The gaps the survey left: what the backseat set out to fill.
        first = self.survey_detection or det
        gaps = [ReportGap.of(g) for g in (first.gaps if first else [])]
        plan = [PlanEntry(kind="transit" if p.kind in ("hold", "sight") else p.kind,
                          purpose="sight" if p.kind == "sight" else None,
                          target_or_gap_id=p.ref_id, planning_s=round(p.planning_s, 4),
                          length_m=round(p.path.length_m, 2),
                          path=[tuple(round(float(v), 2) for v in pt) for pt in p.path.points])
                for p in self.paths]
        planning = [p.planning_s for p in self.paths if p.planning_s > 0]
        final = self.coverage.percent()
        st = self.status
        return MissionReport(
            scenario=self.scenario.name, result=result, reason=reason, handover=handover,
            targets=targets, gaps=gaps, plan=plan,
            trajectory=trajectory or [],
            navigation=navigation.rows if navigation else [],
            trajectory_source=navigation.trajectory_source if navigation else "truth",
            coverage=Coverage(survey_pct=round(self.survey_coverage.percent(), 3),
                              final_pct=round(final, 3)),
            limits=limits, restarts=restarts or [],
            timings=Timings(detect_s=first.detect_s if first else None,
                            first_plan_s=planning[0] if planning else None,
                            total_plan_s=round(sum(planning), 4) if planning else None,
                            wall_s=round(wall_s, 2), speed=speed,
                            real_time_factor=st.real_time_factor if st else None,
                            lockstep_waits=st.lockstep_waits if st else 0,
                            lockstep_wait_s=st.lockstep_wait_s if st else 0.0,
                            lockstep_lapses=st.lockstep_lapses if st else 0,
                            survey_to_report_s=self._survey_to_report_s()),
            timeline=timeline or self.timeline(),
            following=Following(
                cross_track_rms_m=round(math.sqrt(sum(c * c for c in self.cross_track)
                                                  / len(self.cross_track)), 3),
                cross_track_max_m=round(max(abs(c) for c in self.cross_track), 3),
                samples=len(self.cross_track)) if self.cross_track else None,
            drift=Drift(shift=tuple(round(v, 3) for v in self.drift.shift_m),
                        sigma=round(self.drift.sigma_m, 3), updates=self.drift.updates)
            if self.drift else None,
        )

    def _relocation(self, target_id: int) -> ReportRelocation | None:
        """The last time the backseat looked for this target again, if it did."""
        found = [r for r in (self.drift.relocations if self.drift else [])
                 if r.target_id == target_id]
        if not found:
            return None
        r = found[-1]
        return ReportRelocation(
            t=round(r.t_s, 2), seen=r.seen, reason=r.reason,
            shift=None if r.shift_m is None else tuple(round(v, 3) for v in r.shift_m),
            pass_center=tuple(round(v, 3) for v in r.pass_center_m))
