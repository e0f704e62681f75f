"""The detector as a service: detection that goes on for the whole mission.

Pings are batched to a worker process (lower priority, so the control loop comes first) that
keeps a `Detection` and refits the cells that changed as the survey goes, so that the report at
the survey's end needs only the last cells. After the handover it keeps every sounding of the
backseat's passes, and the mission handler asks it (the DETECT query) to detect again after
each subarea is flown: the updated report keeps the targets' ids and says which are new, and
when and in what each target was first found. The latest report and the bathymetry model are
retained on the bus for services that start later.

The compute lease: the runtime holds it for a DETECT query and for every worker job but the
running refits during the survey (background: the survey does not wait for them); the
detector holds it itself from the survey's end to its report (the wait for the last pings).
"""

from __future__ import annotations

import asyncio
import time
from collections import deque
from typing import Any

import numpy as np
from pydantic import Field

from runtime.bus import Subscription
from runtime.service import Service
from runtime.tasks import run_with_daemons
from schemas.base import Model
from schemas.detection import DetectionReport, DetectRequest, RelocateRequest, Relocation
from schemas.frontseat import FrontseatEvent
from schemas.mission import MissionSetup, MissionSpec
from schemas.multibeam import MultibeamPing
from schemas.topics import BATHYMETRY, DETECT, DETECTION, FRONTSEAT_EVENT, MULTIBEAM, RELOCATE
from services.detector.detection import Detection, Findings
from services.detector.relocate import relocate
from services.detector.soundings import PingBuffer
from services.detector.spool import Replay, Spool

BATCH_WALL_S = 0.2  # pings wait at most this long before going to the worker
BATCH_SOUNDINGS = 50_000  # or until this many are waiting
BATCH_POLL_WALL_S = 0.05
UNSURE_PINGS = 4  # the newest pings, which may follow the survey's end, wait for its news
# Pings whose navigation states more than this (1-sigma, m) drift: after the survey, their
# soundings wait for a report, to be filed back into the survey's frame with the drift the
# backseat has measured by then (the mission handler's threshold for sighting targets again).
DRIFTING_SIGMA_M = 0.5
RECENT_MISSION_S = 900.0  # the raw pings kept for finding a target again: its approach

_detection: Detection | None = None  # the worker process's own, for the whole mission


def _warm_up() -> None:
    import services.detector.detection  # noqa: F401 - the worker's imports, done early


def _start(spec: MissionSpec, seed: int) -> None:
    global _detection
    ins = spec.inspection
    _detection = Detection(spec.survey.area, cell=ins.gap_cell,
                           min_target_height=ins.min_target_height,
                           min_soundings=ins.min_soundings,
                           ping_spacing=spec.vehicle.speed / spec.multibeam.rate, seed=seed)


def _feed(soundings: np.ndarray, report: bool) -> Findings | None:
    """In the worker: keep the soundings and refit; the full result when asked for one."""
    assert _detection is not None, "the worker was not started"
    _detection.add(soundings)
    result = _detection.update()
    return result if report else None


def _relocate(soundings: np.ndarray, request: RelocateRequest, spec: MissionSpec,
              seed: int) -> Relocation:
    """In the worker: the target of the request, found again in these soundings alone."""
    ins = spec.inspection
    seen = relocate(soundings, request.expected_m, request.search_radius_m, request.size_m,
                    cell_m=ins.gap_cell, min_target_height_m=ins.min_target_height,
                    ping_spacing_m=spec.vehicle.speed / spec.multibeam.rate, seed=seed)
    return Relocation(t_s=request.t_s, target_id=request.target_id, seen=seen.seen,
                      center_m=seen.center_ne_m, top_depth_m=seen.top_depth_m,
                      size_m=seen.size_m,
                      points=seen.points, reason=seen.reason[:300])


def _ids() -> dict:
    """In the worker: the target ids as they stand (for the spool, at each report)."""
    assert _detection is not None
    return _detection.ids()


def _replay(reported: np.ndarray, ids: dict | None, since: np.ndarray) -> None:
    """In the worker: a dead detector's state again. Every sounding up to its last report in
    one update, which gives the same planes and targets as its updates did one by one, with
    its ids as they stood after that report; then whatever it took since, in one more (no one
    saw the ids of those updates)."""
    assert _detection is not None
    if ids is not None:
        _detection.restore_ids(ids)
    for batch in (reported, since):
        if len(batch):
            _feed(batch, False)


class DetectorParams(Model):
    mission: MissionSpec = Field(default_factory=MissionSpec)
    max_soundings: int = Field(30_000_000, gt=0, description="kept at most; then pings dropped")
    seed: int = Field(0, ge=0)
    survey_pings_wait_s: float = Field(
        0.5, gt=0, description="wall s: how long the survey's report waits for the survey's "
        "last pings once its end is announced (they may still be on their way)")
    spool: str | None = Field(None, description="the run's spool file: every sounding and "
                              "step, appended; a restarted detector carries on from it")


class Detector(Service):
    name = "detector"
    Params = DetectorParams
    reads = (MULTIBEAM, FRONTSEAT_EVENT)
    writes = (DETECTION, BATHYMETRY, DETECT, RELOCATE)

    @classmethod
    def mission_params(cls, setup: MissionSetup) -> dict[str, Any]:
        return {"mission": setup.spec.model_dump(mode="json"),
                "spool": setup.file("spool", ext="bin")}

    async def run(self) -> None:
        spec = self.params.mission
        self.buffer = PingBuffer(spec.multibeam.max_range, self.params.max_soundings)
        self.found: dict[int, tuple[float, str]] = {}  # target id: (t_s, during) first found
        self.reports = 0
        # The newest mission time the data itself told (a ping kept, the survey's end): a
        # report is never stamped before it, though this process's clock, extrapolated
        # between the frontseat's ticks, may lag on a busy host.
        self.heard_t_s = 0.0
        self.surveyed = asyncio.Event()
        self.arrived = asyncio.Event()  # set on every ping, for the survey's last ones
        self.recent: deque[tuple[float, np.ndarray]] = deque()  # (t_s, soundings) as placed
        self.ping_seqs: deque[tuple[float, int]] = deque()  # (t_s, seq) of the recent pings
        self.drifting = False  # the newest ping's navigation drifts (DRIFTING_SIGMA_M)
        self.lock = asyncio.Lock()  # one feed at a time, in order
        pings = self.ctx.subscribe(MULTIBEAM)
        events = self.ctx.subscribe(FRONTSEAT_EVENT)
        queries = self.ctx.queryable(DETECT)
        relocations = self.ctx.queryable(RELOCATE)
        async with self.ctx.worker_pool(1, warm_up=_warm_up) as pool:
            self.pool = pool
            await pool.warmed()
            # Before the service is ready: nothing waits on it, as the warm-up.
            await pool.run(_start, spec, self.params.seed, background=True)
            self.spool: Spool | None = None
            if self.params.spool:
                self.spool, replay = Spool.open(self.params.spool)
                try:
                    await self._resume(replay)
                except BaseException:
                    self.spool.close()
                    raise
            # Ready once warm: warming on the survey's time would take the CPU from it.
            self.ctx.ready()
            try:
                await run_with_daemons(queries.serve(self._on_query, concurrency=1),
                                       relocations.serve(self._on_relocate, concurrency=1),
                                       self._survey_end(events), pings.feed(self._on_ping),
                                       self._stream())
            finally:
                if self.spool is not None:
                    self.spool.close()

    async def _resume(self, replay: Replay) -> None:
        """Carry on from a dead detector's spool: its soundings kept, its updates made again
        in their order (the same state and target ids), its reports counted."""
        if not replay.records:
            return
        started = time.perf_counter()
        reported: list[np.ndarray] = []  # taken up to the last report...
        since: list[np.ndarray] = []  # ...and after it
        ids = None
        for kind, rec in replay.records:
            if kind == "P":
                seq, rows = rec
                self.buffer.keep(seq, rows)
            elif kind == "F":
                since.append(_filed(self.buffer.take(rec["up_to"]), rec.get("shift")))
            else:
                reported += since
                since = []
                ids = rec.get("ids")
                self.reports = rec["seq"] + 1
                for k in rec["new"]:
                    self.found.setdefault(k, (rec["t_s"], rec["during"]))
                if rec["during"] == "survey":
                    self._survey_cut = self.buffer.last_seq
                    self.surveyed.set()

        def joined(batches: list[np.ndarray]) -> np.ndarray:
            return np.concatenate(batches) if batches else np.zeros((0, 3), np.float32)

        await self.pool.run(_replay, joined(reported), ids, joined(since))
        self.log.info("spool_resumed", pings=replay.pings, soundings=replay.soundings,
                      updates=len(reported) + len(since), reports=self.reports,
                      surveyed=self.surveyed.is_set(), torn_bytes=replay.torn_bytes,
                      took_s=round(time.perf_counter() - started, 3))

    async def _fed(self, up_to_seq: int | None, report: bool,
                   shift_m: tuple[float, float] | None = None) -> Findings | None:
        """One update of the worker's detection, spooled first (a restart makes it again). A
        report is waited for; an update without one is background work. `shift_m`: the
        drift the soundings are filed back into the survey's frame by."""
        batch = _filed(self.buffer.take(up_to_seq), shift_m)
        if self.spool is not None:
            self.spool.feed(up_to_seq, report, shift_m)
        return await self.pool.run(_feed, batch, report, background=not report)

    def _on_ping(self, ping: MultibeamPing) -> None:
        taken = self.buffer.add(ping)
        if taken.kept:
            self._keep_recent(ping)
            self.heard_t_s = max(self.heard_t_s, ping.t_s)
            if self.spool is not None:
                self.spool.ping(ping.seq, ping.soundings)
        self.arrived.set()
        if taken.implausible is not None:
            self.log.warning("ping_refused", seq=ping.seq, reason=taken.implausible)
        elif taken.kept and not self.reports:
            b = self.buffer
            self.ctx.detail = f"{b.count} soundings from {b.pings} pings, {b.refused} refused"

    async def _stream(self) -> None:
        """Batches of pings to the worker as they come, so that the grid keeps up and a
        report needs only the last cells. Until the survey's end is known, the newest few
        pings wait: they may turn out to be the backseat's, not the survey's. Every turn
        waits for something: a turn that did not would hold the event loop, and with it the
        pings the survey's report waits for, the health records and the signals."""
        while True:
            await self._batch_due()
            if self._survey_pending():
                await self.surveyed.wait()  # the survey's report takes what is left
                continue
            async with self.lock:
                if self._survey_pending():
                    continue  # its end came while the lock was taken
                if self.surveyed.is_set() and self.drifting:
                    continue  # filed at the next report, with the drift measured by then
                cut = None if self.surveyed.is_set() else self.buffer.last_seq - UNSURE_PINGS
                if self.buffer.waiting_up_to(cut):
                    await self._fed(cut, False)

    def _keep_recent(self, ping: MultibeamPing) -> None:
        self.drifting = (ping.position_sigma_m or 0.0) > DRIFTING_SIGMA_M
        if not self.drifting:
            return  # no target needs finding again
        self.recent.append((ping.t_s, ping.soundings))
        self.ping_seqs.append((ping.t_s, ping.seq))
        while self.recent and self.recent[0][0] < ping.t_s - RECENT_MISSION_S:
            self.recent.popleft()
            self.ping_seqs.popleft()

    async def _on_relocate(self, request: RelocateRequest) -> Relocation:
        await self.surveyed.wait()
        rows = [s for t, s in self.recent if t >= request.since_t_s]
        soundings = np.concatenate(rows) if rows else np.zeros((0, 3), np.float32)
        started = time.perf_counter()
        found = await self.pool.run(_relocate, soundings, request, self.params.mission,
                                    self.params.seed)
        self.log.info("relocated", target=request.target_id, seen=found.seen,
                      center_m=None if found.center_m is None
                      else [round(v, 2) for v in found.center_m],
                      expected_m=[round(v, 2) for v in request.expected_m],
                      soundings=len(soundings), points=found.points, reason=found.reason,
                      took_s=round(time.perf_counter() - started, 3))
        return found

    async def _batch_due(self) -> None:
        """Sleep until a batch is due: every BATCH_WALL_S, sooner when it is big. Polled, as
        pings come fast; always sleeps at least once."""
        started = time.monotonic()
        while True:
            await asyncio.sleep(BATCH_POLL_WALL_S)
            if (self.buffer.waiting_soundings >= BATCH_SOUNDINGS
                    or time.monotonic() - started >= BATCH_WALL_S):
                return

    def _survey_pending(self) -> bool:
        """The survey's end is announced and its report not yet made."""
        return self._survey_cut is not None and not self.surveyed.is_set()

    _survey_cut: int | None = None  # the survey's last ping, once its end is announced

    async def _survey_end(self, events: Subscription[FrontseatEvent]) -> None:
        if self.surveyed.is_set():
            return  # reported before a restart
        async for ev in events:
            if ev.kind == "survey_done":
                break
        else:
            return  # the bus closed first
        announced = time.perf_counter()
        deadline = announced + self.params.survey_pings_wait_s
        self.heard_t_s = max(self.heard_t_s, ev.t_s)
        self._survey_cut = ev.pings if ev.pings is not None else self.buffer.last_seq
        with self.ctx.computing("detect"):
            if ev.pings is not None:  # its last pings may still be on their way
                while (self.buffer.last_seq < ev.pings
                       and (left_s := deadline - time.perf_counter()) > 0):
                    self.arrived.clear()
                    try:
                        await asyncio.wait_for(self.arrived.wait(), left_s)
                    except TimeoutError:
                        break
            b = self.buffer
            self.log.info("survey_done", t_s=ev.t_s, soundings=b.count, pings=b.pings,
                          refused=b.refused, last_ping=ev.pings, seen_ping=b.last_seq)
            await self._report("survey", self._survey_cut, announced)
        self.surveyed.set()

    async def _on_query(self, request: DetectRequest) -> DetectionReport:
        await self.surveyed.wait()
        # A drifting vehicle's pings after the pass asked about (the next sighting, begun)
        # wait for the next report: by then the drift where they were placed is measured.
        up_to = self._seq_at(request.t_s) if request.drift_shift_m is not None else None
        return await self._report(request.during, up_to, time.perf_counter(), request.label,
                                  request.drift_shift_m)

    def _seq_at(self, t_s: float) -> int | None:
        """The last ping at or before mission time t_s (None: every ping kept)."""
        later = [seq for t, seq in self.ping_seqs if t > t_s]
        return min(later) - 1 if later else None

    async def _report(self, during: str, up_to_seq: int | None, since: float,
                      label: str = "",
                      shift_m: tuple[float, float] | None = None) -> DetectionReport:
        async with self.lock:
            started = time.perf_counter()
            result = await self._fed(up_to_seq, True, shift_m)
            assert result is not None
            detect_s = time.perf_counter() - started
            t = max(self.ctx.clock.now(), self.heard_t_s)
            # New since the last report published (the worker's own updates between reports
            # may have seen them first).
            new = [x.id for x in result.targets if x.id not in self.found]
            for k in new:
                self.found[k] = (t, during)
            report = to_message(result, t, self.params.mission.inspection.gap_cell, detect_s,
                                self.reports, during, self.found, new)
            self.ctx.publisher(BATHYMETRY).put(result.bathymetry.model_copy(update={"t_s": t}))
            self.ctx.publisher(DETECTION).put(report)
            if self.spool is not None:
                self.spool.report(report.seq, t, during, new, await self.pool.run(_ids))
            self.reports += 1
        self.log.info("detection_done", seq=report.seq, during=during, label=label,
                      soundings=result.soundings, targets=len(report.targets),
                      new=new, merged=report.merged,
                      gaps=len(report.gaps), detect_s=round(detect_s, 4),
                      latency_s=round(time.perf_counter() - since, 4),
                      rejected=len(result.rejected), changed_cells=result.changed_cells,
                      stages={k: round(v, 4) for k, v in result.timings.items()})
        self.ctx.detail = (f"report {report.seq}: {len(report.targets)} targets, "
                           f"{len(report.gaps)} gaps from {result.soundings} soundings, "
                           f"{self.buffer.refused} refused")
        return report


def _filed(batch: np.ndarray, shift_m: tuple[float, float] | list[float] | None) -> np.ndarray:
    """Soundings placed in today's navigation frame, back in the survey's."""
    if shift_m is None or not len(batch):
        return batch
    return batch - np.array([shift_m[0], shift_m[1], 0.0], dtype=batch.dtype)


def to_message(result: Findings, t_s: float, cell_m: float, detect_s: float, seq: int = 0,
               during: str = "survey", found: dict[int, tuple[float, str]] | None = None,
               new_ids: list[int] | None = None) -> DetectionReport:
    """The bus message of a result; `found`: when and in what each target id first came (of
    the ids merged into others, only those a report has told are news)."""
    found = found or {}

    def first(target_id: int) -> dict:
        t_first, during_first = found.get(target_id, (t_s, during))
        return {"found_t_s": t_first, "found_in": during_first}

    return DetectionReport(
        t_s=t_s, seq=seq, during=during,
        new_ids=list(result.new_ids if new_ids is None else new_ids),
        merged={k: v for k, v in result.merged.items() if k in found},
        soundings=result.soundings, cell_m=cell_m, detect_s=detect_s,
        targets=[t.model_copy(update=first(t.id)) for t in result.targets],
        gaps=result.gaps,
    )
