"""One campaign mission, isolated: an `auv run` of its own (a free router port on this host,
its own AUV_HOME and run directory, its own session), limited in wall time, scored in truth
where it ran. Whatever it started is ended however it ends, and its files come back whole.
No Dask here: run.py makes this a task."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import yaml
from pydantic import ValidationError

from runtime.security import live_processes
from schemas.campaign import CampaignMission, MissionOutcome
from schemas.report import MissionReport
from scoring import score

MARK = "AUV_CAMPAIGN_MISSION"  # in the environment of every process a mission starts
CAMPAIGN_MARK = "AUV_CAMPAIGN"  # and the campaign's, for a sweep after a worker died
STOP_GRACE_WALL_S = 20.0  # after SIGINT, for `auv run` to stop its services; then SIGKILL
POLL_WALL_S = 0.5
# What comes back of a run's directory: the report and map, what `auv run` printed, the
# services' logs and the mission's own files; the detector's spool (tens of MB) stays.
KEPT_SUFFIXES = (".log", ".json", ".png", ".txt")


# A worker killed outright cannot stop its mission: `auv run` is then sent SIGTERM, on which it
# stops its services itself (Linux's parent-death signal, set by util-linux's setpriv).
DIE_WITH_PARENT = ["setpriv", "--pdeathsig", "TERM", "--"] if shutil.which("setpriv") else []


def work_prefix(campaign: str) -> str:
    return f"auv-campaign-{campaign}-" if campaign else "auv-campaign-"


def end_campaign(campaign: str) -> list[int]:
    """After the cluster is gone: end what any of the campaign's missions left on this host
    (a worker killed mid-mission), and remove their working folders (AUV_HOME with them)."""
    killed = end_marked(campaign, CAMPAIGN_MARK)
    for d in Path(tempfile.gettempdir()).glob(f"{work_prefix(campaign)}*"):
        shutil.rmtree(d, ignore_errors=True)
    return killed


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def fly(mission: CampaignMission, *, speed: str = "max", limit_s: float = 900.0,
        stop: Callable[[], bool] = lambda: False, worker: str = "",
        campaign: str = "", launch: str | None = None) -> MissionOutcome:
    """Fly `mission` to its end, its wall-time limit, or until `stop()` says so (then the
    outcome's result is "stopped": nothing of it is to be kept). `campaign` marks what it
    starts and its working folder, for end_campaign. `launch`: the launch file of `auv run`
    (None: its default)."""
    if mission.scenario is None:
        return MissionOutcome(name=mission.name, result="invalid", reason=mission.error,
                              worker=worker)
    work = Path(tempfile.mkdtemp(prefix=f"{work_prefix(campaign)}{mission.name}-"))
    mark = uuid.uuid4().hex
    started = time.monotonic()
    try:
        scenario_file = work / "scenario.yaml"
        scenario_file.write_text(yaml.safe_dump(mission.scenario.model_dump(mode="json")))
        env = {**os.environ, "AUV_HOME": str(work / "home"), MARK: mark,
               CAMPAIGN_MARK: campaign, "PYTHONUNBUFFERED": "1"}
        cmd = [*DIE_WITH_PARENT, sys.executable, "-m", "runtime", "run",
               "--scenario", str(scenario_file), "--speed", speed,
               "--report", str(work / "report.json"), "--plot", str(work / "map.png"),
               "--listen", f"tcp/127.0.0.1:{free_port()}",
               *(("--launch", launch) if launch else ())]
        with open(work / "auv-run.txt", "wb") as printed:
            proc = subprocess.Popen(cmd, cwd=work, env=env, stdout=printed,
                                    stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    start_new_session=True)
            ended = _watch(proc, started, limit_s, stop)
        wall_s = time.monotonic() - started
        if ended == "stopped":
            return MissionOutcome(name=mission.name, result="stopped", reason="stopped",
                                  worker=worker, wall_s=wall_s)
        files = _files(work)
        if ended == "timeout":
            return MissionOutcome(name=mission.name, result="timeout", worker=worker,
                                  reason=f"no end within its limit of {limit_s:.0f} s of wall "
                                  "time: stopped", wall_s=wall_s, files=files)
        return _scored(mission, work, proc.returncode, wall_s, worker, files)
    finally:
        end_marked(mark)
        shutil.rmtree(work, ignore_errors=True)


def _watch(proc: subprocess.Popen, started: float, limit_s: float,
           stop: Callable[[], bool]) -> str:
    """How the run ended: "exited", "timeout" or "stopped" (the last two stopped here)."""
    while proc.poll() is None:
        why = "stopped" if stop() else "timeout" if time.monotonic() - started > limit_s \
            else None
        if why is not None:
            _stop(proc)
            return why
        time.sleep(POLL_WALL_S)
    return "exited"


def _stop(proc: subprocess.Popen) -> None:
    """As Ctrl-C would: `auv run` stops its services in order; SIGKILL to its group after
    STOP_GRACE_WALL_S (what is left in other groups, end_marked ends)."""
    try:
        proc.send_signal(signal.SIGINT)
        proc.wait(STOP_GRACE_WALL_S)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


def marked(mark: str, name: str = MARK) -> list[int]:
    """The live processes (zombies are dead) whose environment holds `name`=`mark`, but this
    one."""
    found = live_processes(environ=f"{name}={mark}\0".encode())
    return [pid for pid in found if pid != os.getpid()]


def end_marked(mark: str, name: str = MARK) -> list[int]:
    """SIGKILL every live process whose environment holds this mark: services live in process
    groups of their own, and a run killed outright leaves them."""
    killed = []
    for pid in marked(mark, name):
        try:
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
        except ProcessLookupError:
            pass
    return killed


def _files(work: Path) -> dict[str, bytes]:
    out = {}
    for p in sorted(work.rglob("*")):
        rel = p.relative_to(work)
        if p.is_file() and not p.is_symlink() and p.suffix in KEPT_SUFFIXES \
                and rel.parts[0] != "home" and rel.name != "scenario.yaml":
            # a run's own folder flattens into logs/: one run a mission
            out[str(Path("logs", p.name) if rel.parts[0] == "runs" else rel)] = p.read_bytes()
    return out


def _scored(mission: CampaignMission, work: Path, code: int | None, wall_s: float,
            worker: str, files: dict[str, bytes]) -> MissionOutcome:
    assert mission.scenario is not None
    try:
        report = MissionReport.model_validate_json((work / "report.json").read_bytes())
    except (OSError, ValidationError) as exc:
        printed = files.get("auv-run.txt", b"").decode(errors="replace").strip().splitlines()
        last = printed[-1] if printed else ""
        why = "no report" if isinstance(exc, OSError) else "a report that does not validate"
        return MissionOutcome(name=mission.name, result="no_report", worker=worker,
                              reason=f"auv run exited {code} with {why}: {last}"[:300],
                              wall_s=wall_s, files=files)
    sc = score(report, mission.scenario)
    mission_s = report.trajectory[-1][0] if report.trajectory else None
    return MissionOutcome(
        name=mission.name, result=report.result, reason="; ".join(sc.reasons)[:1000],
        worker=worker, wall_s=wall_s, mission_s=mission_s, score=sc,
        plan_worst_s=max((p.planning_s for p in report.plan), default=None), files=files)
