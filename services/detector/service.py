"""The detector as a service: soundings in during the survey, targets and gaps out after it.

It keeps every ping's soundings as they arrive (a reference per ping, one concatenation at
the end), and when the frontseat says the survey is done it runs `detect` in a worker
process, so that the event loop, its health and its clock go on meanwhile. The report and
the bathymetry model are retained on the bus for services that start later.
"""

from __future__ import annotations

import asyncio
import math
import multiprocessing as mp
import signal
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from pydantic import Field

from runtime.service import Service
from schemas.base import Model
from schemas.detection import CoverageGap, DetectedTarget, DetectionReport
from schemas.mission import MissionSpec
from schemas.multibeam import MultibeamPing
from schemas.topics import BATHYMETRY, DETECTION, FRONTSEAT_EVENT, MULTIBEAM
from services.detector.detect import DetectResult, detect


class DetectorParams(Model):
    mission: MissionSpec = Field(default_factory=MissionSpec)
    max_soundings: int = Field(30_000_000, gt=0, description="kept at most; then pings dropped")
    seed: int = Field(0, ge=0)


def plausible(ping: MultibeamPing, max_range_m: float) -> str | None:
    """Why a well-formed ping still cannot be right, or None."""
    if ping.soundings.shape[0] > ping.beams:
        return f"{ping.soundings.shape[0]} soundings from {ping.beams} beams"
    if ping.soundings.shape[0]:
        origin = np.array([ping.north_m, ping.east_m, ping.depth_m], dtype=np.float32)
        reach = np.linalg.norm(ping.soundings - origin, axis=1).max()
        if reach > max_range_m * 1.05 + 1.0:
            return f"a sounding {reach:.0f} m away, beyond the sonar's {max_range_m:g} m"
    return None


def _worker_init() -> None:
    """The worker leaves Ctrl-C to the service, which shuts the pool down in order."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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

    async def run(self) -> None:
        self.chunks: list[np.ndarray] = []
        self.count = 0
        self.refused = 0
        self.done = False
        # A spawned worker: forking a process that runs Zenoh's threads is not safe. Warm it
        # up now, while the survey runs, so detection does not pay for the start.
        with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"),
                                 initializer=_worker_init) as pool:
            warm = asyncio.get_running_loop().run_in_executor(pool, _warm_up)
            async with asyncio.TaskGroup() as tg:
                collecting = tg.create_task(self._collect())
                try:
                    await self._wait_for_survey_end()
                    await warm
                    await self._detect(pool)
                finally:
                    collecting.cancel()

    async def _collect(self) -> None:
        max_range = self.params.mission.multibeam.max_range
        async for ping in self.ctx.subscribe(MULTIBEAM):
            if self.done:
                continue  # the backseat's own passes are not the survey's
            why = plausible(ping, max_range)
            if why is not None:
                self.refused += 1
                self.log.warning("ping_refused", seq=ping.seq, reason=why)
                continue
            if self.count + len(ping.soundings) > self.params.max_soundings:
                self.refused += 1
                continue
            self.chunks.append(ping.soundings)
            self.count += len(ping.soundings)
            self.ctx.detail = (f"{self.count} soundings from {len(self.chunks)} pings, "
                               f"{self.refused} refused")

    async def _wait_for_survey_end(self) -> None:
        async for ev in self.ctx.subscribe(FRONTSEAT_EVENT):
            if ev.kind == "survey_done":
                self.log.info("survey_done", t_s=ev.t_s, soundings=self.count,
                              pings=len(self.chunks), refused=self.refused)
                return

    async def _detect(self, pool: ProcessPoolExecutor) -> None:
        # Let pings still in flight at the survey's end land before the cut.
        await self.ctx.clock.sleep(1.0)
        self.done = True
        spec = self.params.mission
        soundings = np.concatenate(self.chunks) if self.chunks else np.zeros((0, 3), np.float32)
        self.chunks = []
        started = time.perf_counter()
        loop = asyncio.get_running_loop()
        result = await loop.run_in_executor(pool, run_detect, soundings, spec, self.params.seed)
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
                           f"{result.soundings} soundings, {self.refused} refused")
        await asyncio.Event().wait()  # keep serving the retained report until stopped
