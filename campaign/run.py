"""A campaign on Dask: each mission a task (fly.py) on a worker, a local cluster of K worker
processes unless a running scheduler is named; the results saved as they come, the table and
summary at the end, progress meanwhile. Ctrl-C stops every mission; a rerun on the same DIR
flies only what is missing; a mission whose worker is lost is flown again elsewhere, once."""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import dask
from distributed import (
    Client,
    Event,
    KilledWorker,
    LocalCluster,
    as_completed,
    get_client,
    get_worker,
)

from campaign import summary, table
from campaign.fly import end_campaign, fly
from schemas.campaign import CampaignMission, CampaignRow, MissionOutcome

TOPIC = "auv-campaign"  # a worker logs each mission it begins here: the attempts
ATTEMPTS_MAX = 2  # a mission whose worker is lost is flown once more, no more
STOP_WAIT_WALL_S = 40.0  # after Ctrl-C, for the missions to stop before the cluster goes
STOP_POLL_WALL_S = 2.0  # how often a mission asks whether the campaign is stopping


@dataclass
class CampaignSettings:
    out: Path
    workers: int = 2
    scheduler: str | None = None
    speed: str = "max"
    limit_s: float = 900.0
    launch: str | None = None  # every mission's launch file; None: `auv run`'s default


def mission_task(mission: CampaignMission, settings: CampaignSettings, token: str,
                 key: str) -> MissionOutcome:
    """A mission, run on a Dask worker. It says where it begins (a second beginning is a
    second attempt, after a lost worker: a third is not flown) and stops when the campaign's
    stop event is set."""
    worker = get_worker()
    name = str(worker.name)
    client = get_client()
    begun = [e for _, e in client.get_events(TOPIC) if e.get("key") == key]
    worker.log_event(TOPIC, {"key": key, "mission": mission.name, "worker": name})
    if len(begun) >= ATTEMPTS_MAX:
        return MissionOutcome(name=mission.name, result="lost", worker=name,
                              reason=f"its worker was lost {len(begun)} times: "
                              + ", ".join(str(e.get("worker")) for e in begun))
    stop = Event(stop_name(token), client=client)
    asked = [-math.inf, False]

    def stopping() -> bool:
        now = time.monotonic()
        if now - asked[0] >= STOP_POLL_WALL_S:
            asked[0] = now
            with contextlib.suppress(Exception):  # a scheduler out of reach: fly on
                asked[1] = bool(stop.is_set())
        return bool(asked[1])

    if stopping():  # begun (or begun again, on a worker restarted) after Ctrl-C
        return MissionOutcome(name=mission.name, result="stopped", reason="stopped",
                              worker=name)
    return fly(mission, speed=settings.speed, limit_s=settings.limit_s, stop=stopping,
               worker=name, campaign=token, launch=mission.launch or settings.launch)


def stop_name(token: str) -> str:
    return f"auv-campaign-stop-{token}"


@contextlib.contextmanager
def cluster(settings: CampaignSettings) -> Iterator[Client]:
    """A client of the named scheduler, or of a local cluster of one-thread worker processes
    (each runs one mission at a time: a mission is two cores' worth of processes already)."""
    config = {"distributed.scheduler.allowed-failures": ATTEMPTS_MAX - 1,
              "distributed.scheduler.worker-saturation": 1.0}
    with dask.config.set(config):
        if settings.scheduler:
            with Client(settings.scheduler, timeout="30s") as client:
                yield client
            return
        with LocalCluster(n_workers=settings.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None, scheduler_port=0,
                          silence_logs=logging.ERROR) as local, Client(local) as client:
            yield client


@dataclass
class CampaignOutcome:
    rows: list[CampaignRow]
    flown: int
    wall_s: float
    interrupted: bool = False

    @property
    def clean(self) -> bool:
        return not self.interrupted and all(r.passed for r in self.rows)


def say(line: str) -> None:
    print(line, file=sys.stderr)


def run(missions: list[CampaignMission], settings: CampaignSettings,
        progress: Callable[[str], None] = say) -> CampaignOutcome:
    out = settings.out
    out.mkdir(parents=True, exist_ok=True)
    names = {m.name for m in missions}
    rows = {name: r for name, r in table.done(out).items() if name in names}
    todo = [m for m in missions if m.name not in rows]
    progress(f"campaign: {len(missions)} mission(s), {len(rows)} already reported in "
                      f"{out}, {len(todo)} to fly")
    started = time.monotonic()
    interrupted = False
    for m in [m for m in todo if m.scenario is None]:  # never flown: no worker needed
        rows[m.name] = _saved(out, m, MissionOutcome(name=m.name, result="invalid",
                                                     reason=m.error))
    todo = [m for m in todo if m.scenario is not None]
    if todo:
        try:
            _fly_all(todo, settings, rows, progress)
        except KeyboardInterrupt:
            interrupted = True
    ordered = [rows[m.name] for m in missions if m.name in rows]
    table.write_csv(out, ordered)
    wall_s = time.monotonic() - started
    summary.write(out, ordered, table.scores(out, ordered), wall_s)
    return CampaignOutcome(rows=ordered, flown=len(todo), wall_s=wall_s, interrupted=interrupted)


def _fly_all(todo: list[CampaignMission], settings: CampaignSettings,
             rows: dict[str, CampaignRow], progress: Callable[[str], None]) -> None:
    token = uuid.uuid4().hex[:12]
    try:
        with cluster(settings) as client:
            _submit_and_collect(client, todo, settings, rows, token, progress)
    finally:
        end_campaign(token)  # on this host: what a lost local worker's mission left


def _submit_and_collect(client: Client, todo: list[CampaignMission],
                        settings: CampaignSettings, rows: dict[str, CampaignRow], token: str,
                        progress: Callable[[str], None]) -> None:
    stop = Event(stop_name(token), client=client)
    futures = {}
    for m in todo:
        key = f"mission-{m.name}-{token}"
        futures[client.submit(mission_task, m, settings, token, key, key=key,
                              pure=False)] = (m, key)
    bar = CampaignProgress(len(todo), progress)
    try:
        for fut in as_completed(futures):
            m, key = futures[fut]
            outcome = _outcome(fut, m)
            if outcome.result == "stopped":
                continue
            attempts = max(1, len([e for _, e in client.get_events(TOPIC)
                                   if e.get("key") == key]))
            r = rows[m.name] = _saved(settings.out, m, outcome, attempts)
            bar.done(r, running=_running(client))
    except KeyboardInterrupt:
        progress("campaign: stopping every mission (Ctrl-C)")
        stop.set()
        _wait(list(futures), STOP_WAIT_WALL_S)
        client.cancel(list(futures), force=True)
        raise
    finally:
        bar.close()


def _outcome(fut, m: CampaignMission) -> MissionOutcome:
    if fut.status == "finished":
        return fut.result()
    exc = fut.exception()
    if isinstance(exc, KilledWorker):
        return MissionOutcome(name=m.name, result="lost",
                              reason=f"its workers were lost: {exc}"[:500])
    return MissionOutcome(name=m.name, result="failed",
                          reason=f"{type(exc).__name__}: {exc}"[:500])


def _saved(out: Path, m: CampaignMission, outcome: MissionOutcome,
           attempts: int = 1) -> CampaignRow:
    r = table.row(m, outcome, attempts)
    table.save(out, outcome, r)
    return r


def _running(client: Client) -> int:
    with contextlib.suppress(Exception):
        return sum(len(v) for v in client.processing().values())
    return 0


def _wait(futures: list, within_s: float) -> None:
    end = time.monotonic() + within_s
    while time.monotonic() < end and any(f.status == "pending" for f in futures):
        time.sleep(0.5)


class CampaignProgress:
    """One line: missions done of all, failing, running, and the time left at the pace so far;
    rewritten in place on a terminal, a line per mission elsewhere."""

    def __init__(self, total: int, say: Callable[[str], None]) -> None:
        self.total, self.say = total, say
        self.finished = self.failing = 0
        self.t0 = time.monotonic()
        self.tty = sys.stderr.isatty()

    def done(self, r: CampaignRow, running: int) -> None:
        self.finished += 1
        self.failing += not r.passed
        spent = time.monotonic() - self.t0
        left = spent / self.finished * (self.total - self.finished)
        line = (f"[{self.finished}/{self.total}] {self.failing} failing, {running} running, "
                f"~{_clock(left)} left | {r.name}: {r.result}"
                + ("" if r.passed else f" ({r.reason[:80]})"))
        if self.tty:
            sys.stderr.write("\r\x1b[2K" + line)
            sys.stderr.flush()
        else:
            self.say(line)

    def close(self) -> None:
        if self.tty and self.finished:
            sys.stderr.write("\n")


def _clock(s: float) -> str:
    s = max(0, math.ceil(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"
