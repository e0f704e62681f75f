"""The detector as a service: soundings in during the survey, targets and gaps out after it.

It keeps the survey's pings as they arrive (`SurveySoundings`), and when the frontseat says the
survey is done it runs `detect` in a worker process, so that the event loop, its health and
its clock go on meanwhile. The report and the bathymetry model are retained on the bus for
services that start later.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from pydantic import Field

from runtime.bus import Subscription
from runtime.service import Service
from runtime.tasks import run_with_daemons, until_cancelled
from runtime.workers import WorkerPool
from schemas.base import Model
from schemas.detection import CoverageGap, DetectedTarget, DetectionReport
from schemas.frontseat import FrontseatEvent
from schemas.mission import MissionSetup, MissionSpec
from schemas.multibeam import MultibeamPing
from schemas.topics import BATHYMETRY, DETECTION, FRONTSEAT_EVENT, MULTIBEAM
from services.detector.detect import DetectResult, detect
from services.detector.soundings import SurveySoundings

# Pings still in flight when the survey ends belong to it: mission seconds before the cut.
SURVEY_TAIL_S = 1.0


class DetectorParams(Model):
    mission: MissionSpec = Field(default_factory=MissionSpec)
    max_soundings: int = Field(30_000_000, gt=0, description="kept at most; then pings dropped")
    seed: int = Field(0, ge=0)


def _warm_up() -> None:
    import services.detector.detect  # noqa: F401 - the worker's imports, done early


def run_detect(soundings: np.ndarray, spec: MissionSpec, seed: int) -> DetectResult:
    ins = spec.inspection
    return detect(soundings, spec.survey.area, cell=ins.gap_cell,
                  min_target_height=ins.min_target_height, min_soundings=ins.min_soundings,
                  seed=seed)


def to_message(result: DetectResult, t_s: float, cell_m: float,
               detect_s: float) -> DetectionReport:
    return DetectionReport(
        t_s=t_s, soundings=result.soundings, cell_m=cell_m, detect_s=detect_s,
        targets=[DetectedTarget(id=t.id, center_m=t.center, size_m=t.size,
                                yaw_rad=math.radians(t.yaw), top_depth_m=t.top_depth,
                                points=t.points) for t in result.targets],
        gaps=[CoverageGap(id=g.id, polygon_m=g.polygon, area_m2=g.area, cells=cells)
              for g, cells in zip(result.gaps, result.gap_cells, strict=True)],
    )


class Detector(Service):
    name = "detector"
    Params = DetectorParams
    reads = (MULTIBEAM, FRONTSEAT_EVENT)
    writes = (DETECTION, BATHYMETRY)

    @classmethod
    def mission_params(cls, setup: MissionSetup) -> dict[str, Any]:
        return {"mission": setup.spec.model_dump(mode="json")}

    async def run(self) -> None:
        self.survey = SurveySoundings(self.params.mission.multibeam.max_range,
                                      self.params.max_soundings)
        pings = self.ctx.subscribe(MULTIBEAM)
        events = self.ctx.subscribe(FRONTSEAT_EVENT)
        # Warmed now, while the survey runs, so that detection does not pay for the start.
        async with WorkerPool(1, warm_up=_warm_up, name=self.ctx.name) as pool:
            # Ready once warm: warming on the survey's time would take the CPU from it.
            await pool.warmed()
            self.ctx.ready()
            await run_with_daemons(self._detect_after_survey(events, pool),
                                   pings.feed(self._on_ping))

    def _on_ping(self, ping: MultibeamPing) -> None:
        taken = self.survey.add(ping)
        if taken.implausible is not None:
            self.log.warning("ping_refused", seq=ping.seq, reason=taken.implausible)
        elif taken.kept:
            s = self.survey
            self.ctx.detail = f"{s.count} soundings from {s.pings} pings, {s.refused} refused"

    async def _detect_after_survey(self, events: Subscription[FrontseatEvent],
                                   pool: WorkerPool) -> None:
        async for ev in events:
            if ev.kind == "survey_done":
                s = self.survey
                self.log.info("survey_done", t_s=ev.t_s, soundings=s.count, pings=s.pings,
                              refused=s.refused)
                break
        else:
            return  # the bus closed first
        await self.ctx.clock.sleep(SURVEY_TAIL_S)
        soundings = self.survey.cut()
        spec = self.params.mission
        with self.ctx.computing("detect"):
            started = time.perf_counter()
            result = await pool.run(run_detect, soundings, spec, self.params.seed)
            detect_s = time.perf_counter() - started
            t = self.ctx.clock.now()
            report = to_message(result, t, spec.inspection.gap_cell, detect_s)
            bathymetry = result.bathymetry.model_copy(update={"t_s": t})
            self.ctx.publisher(BATHYMETRY).put(bathymetry)
            self.ctx.publisher(DETECTION).put(report)
        self.log.info("detection_done", soundings=result.soundings, targets=len(report.targets),
                      gaps=len(report.gaps), detect_s=round(detect_s, 3),
                      stages={k: round(v, 3) for k, v in result.timings.items()})
        self.ctx.detail = (f"{len(report.targets)} targets, {len(report.gaps)} gaps from "
                           f"{result.soundings} soundings, {self.survey.refused} refused")
        await until_cancelled()  # the retained report is served by this publisher
