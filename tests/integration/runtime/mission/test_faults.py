"""Faults, on a real router with real processes: services killed at the worst moments, a
stopped follower, hostile messages, a killed launcher, runs side by side. Each test says what
the vehicle and the report must do, and that nothing of the run is left behind."""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import signal
import subprocess
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import numpy as np
import pytest
import yaml

from runtime import security
from runtime.bus import Bus, BusConfig
from schemas.detection import DetectionReport
from schemas.frontseat import Mode
from schemas.health import Health
from schemas.nav import NavState, Setpoint
from schemas.planning import FollowPath, Route
from schemas.report import MissionReport
from schemas.topic import Policy
from schemas.topics import (
    DETECTION,
    FOLLOW_PATH,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    HEALTH,
    NAV,
    SETPOINT,
)
from tests.conftest import REPO, auv_command, child_env, free_port, join_vehicle
from tests.integration.runtime.mission.test_mission import tiny_scenario

# Each is a whole mission or two: a suite of its own (`make test-faults`), run by .ci/run.
pytestmark = pytest.mark.faults

LAUNCH = yaml.safe_load((REPO / "launch" / "default.yaml").read_text())


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


class Run:
    """An `auv run` in the background, a bus joined to its router, and the pid of every
    service heard (its process group too: services lead their own)."""

    def __init__(self, proc: subprocess.Popen, endpoint: str, report: Path) -> None:
        self.proc = proc
        self.endpoint = endpoint
        self.report_file = report
        self.bus: Bus | None = None
        self.pids: dict[str, set[int]] = {}
        self._health = None

    def listen(self) -> None:
        assert self.bus is not None
        self._health = self.bus.subscribe(HEALTH, policy=Policy.LOSSLESS, capacity=4096)

    def heard(self) -> dict[str, set[int]]:
        while True:
            try:
                h: Health = self._health.take_nowait()
            except IndexError:
                return self.pids
            self.pids.setdefault(h.service, set()).add(h.pid)

    async def pid_of(self, service: str, timeout_s: float = 60.0) -> int:
        """The newest pid heard of `service` that is alive."""
        deadline = time.monotonic() + timeout_s
        while True:
            self.heard()
            live = [p for p in self.pids.get(service, ()) if alive(p)]
            if live:
                return max(live)
            assert time.monotonic() < deadline, f"no live {service} heard"
            await asyncio.sleep(0.1)

    async def finish(self, timeout_s: float = 240.0) -> tuple[int, str, MissionReport]:
        """Wait for the run to end, hearing its services meanwhile; its exit, its output and
        its report."""
        code, out = await self.end(timeout_s)
        return code, out, MissionReport.model_validate_json(self.report_file.read_text())

    async def end(self, timeout_s: float = 240.0) -> tuple[int, str]:
        """Wait for the run to end, hearing its services meanwhile; its exit and output."""
        assert self.bus is not None
        reading = asyncio.create_task(asyncio.to_thread(self.proc.communicate,
                                                        timeout=timeout_s))
        while not reading.done():
            self.heard()
            await asyncio.sleep(0.2)
        self.heard()
        await self.bus.close()
        self.bus = None
        out, _ = await reading
        print(out[-5000:])
        return self.proc.returncode, out

    def leftovers(self) -> list[int]:
        """Any process of the run still alive: its services (by pid) and whatever is in
        their process groups (workers)."""
        left = set()
        for pids in self.pids.values():
            for pid in pids:
                if alive(pid):
                    left.add(pid)
                left.update(security.group_members(pid))
        return sorted(left)


@asynccontextmanager
async def auv_run(tmp: Path, *, speed: str = "max", launch: dict | None = None,
                  scenario: Path | None = None, cwd: Path = REPO,
                  report: bool = True) -> AsyncIterator[Run]:
    """`auv run` on the tiny mission (or `scenario`) on its own port, as fast as the lockstep
    allows, watched on the bus as the operator; its whole process group killed at the end if
    still there, and every process of it."""
    path = scenario or tiny_scenario(tmp)[0]
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    report_file = tmp / "report.json"
    args = ["run", "--scenario", str(path), "--speed", speed, "--listen", endpoint]
    if report:
        args += ["--report", str(report_file)]
    if launch is not None:
        launch_file = tmp / "launch.yaml"
        launch_file.write_text(yaml.safe_dump(launch))
        args += ["--launch", str(launch_file)]
    proc = subprocess.Popen(  # noqa: ASYNC220 - started once; the test waits on the bus
        auv_command(*args), cwd=cwd, env=child_env(), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True)
    run = Run(proc, endpoint, report_file)
    try:
        run.bus = await join_vehicle(endpoint)
        run.listen()
        yield run
    finally:
        if run.bus is not None:
            await run.bus.close()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for pid in run.leftovers():  # never leave anything behind, whatever happened
            os.kill(pid, signal.SIGKILL)


async def wait_event(events, kind: str, timeout_s: float = 120.0):
    async with asyncio.timeout(timeout_s):
        while (ev := await events.next(timeout_s=timeout_s)).kind != kind:
            pass
    return ev


async def kill_at(tmp: Path, service: str, kind: str, scenario: Path | None = None
                  ) -> tuple[int, str, MissionReport, Run]:
    """`auv run` with `service` killed (SIGKILL) at the first frontseat event `kind`; its
    exit, output and report once it ended, and the run, checked to have left no process."""
    async with auv_run(tmp, scenario=scenario) as run:
        assert run.bus is not None
        events = run.bus.subscribe(FRONTSEAT_EVENT)
        pid = await run.pid_of(service)
        await wait_event(events, kind)
        os.kill(pid, signal.SIGKILL)
        code, out, report = await run.finish()
        assert run.leftovers() == [], "processes left after auv run ended"
    return code, out, report, run


def control_changes(report: MissionReport) -> int:
    """Mode changes between BACKSEAT and LOITER after the handover."""
    modes = [e.mode for e in report.timeline if e.mode in (Mode.BACKSEAT, Mode.LOITER)]
    return sum(a is not b for a, b in itertools.pairwise(modes))


@pytest.mark.timeout(300)
async def test_a_planner_killed_at_the_handover_is_restarted_and_every_subarea_is_flown(
        tmp_path: Path):
    code, out, report, run = await kill_at(tmp_path, "planner", "handover")
    assert report.result == "completed", report.reason
    assert code == 0
    assert [r.service for r in report.restarts] == ["planner"]
    assert "SIGKILL" in report.restarts[0].reason
    assert "skipped" not in report.reason
    assert report.coverage.final_pct >= 99.0
    assert "restarts: 1: planner" in out
    assert len(run.pids["planner"]) == 2  # the dead one and its successor


@pytest.mark.timeout(300)
async def test_a_detector_killed_at_the_survey_end_is_restarted_and_the_target_inspected(
        tmp_path: Path):
    path, scenario = tiny_scenario(tmp_path)
    code, _, report, _ = await kill_at(tmp_path, "detector", "survey_done", scenario=path)
    assert report.result == "completed", report.reason
    assert code == 0
    assert [r.service for r in report.restarts] == ["detector"]
    (truth,) = scenario.targets
    (found,) = report.targets
    assert np.hypot(*np.subtract(found.center, truth.center)) < 1.5
    assert [p.target_or_gap_id for p in report.plan if p.kind == "inspect"] == [found.id]
    log = (Path(report.run_dir) / "tiny.log").read_text()
    resumed = [json.loads(line) for line in log.splitlines()
               if '"event":"spool_resumed"' in line]
    assert resumed and resumed[0]["pings"] > 100  # the survey's soundings, from the spool


@pytest.mark.timeout(300)
async def test_the_follower_stopped_for_five_seconds_changes_control_at_most_twice(
        tmp_path: Path):
    async with auv_run(tmp_path, speed="20") as run:
        assert run.bus is not None
        events = run.bus.subscribe(FRONTSEAT_EVENT)
        follower = await run.pid_of("follower")
        await wait_event(events, "control_granted")
        await asyncio.sleep(1.0)
        os.kill(follower, signal.SIGSTOP)
        try:
            await asyncio.sleep(5.0)
        finally:
            os.kill(follower, signal.SIGCONT)
        code, _, report = await run.finish()
    assert report.result == "completed", report.reason
    assert code == 0
    assert 1 <= control_changes(report) <= 2, report.timeline


@pytest.mark.timeout(300)
async def test_hostile_messages_from_other_identities_never_reach_a_service(tmp_path: Path):
    """With the follower's own credentials and with the monitor's: a fake empty detection, a
    hostile path, a wild setpoint, fake navigation. The router refuses them all; the real
    target is inspected, and the report's limits are the frontseat's own."""
    path, scenario = tiny_scenario(tmp_path)
    async with auv_run(tmp_path, scenario=path) as run:
        assert run.bus is not None
        creds = security.credentials_file(run.endpoint)
        follower = security.load(security.service_file(creds, "follower"))
        detector = security.load(security.service_file(creds, "detector"))
        # Each sends what is not its own to send; the monitor sends anything.
        sends = [(follower.service, (DETECTION, FOLLOW_PATH, NAV)),  # junk setpoints too
                 (detector.service, (SETPOINT, FOLLOW_PATH, NAV)),
                 (follower.monitor, (DETECTION, FOLLOW_PATH, SETPOINT, NAV))]
        intruders = []
        for identity, topics in sends:
            bus = await Bus.open(BusConfig(connect=(run.endpoint,),
                                           extra=security.client_config(identity)), "auv1")
            intruders.append((bus, topics))
        # What reaches the vehicle's subscribers, heard by the operator.
        seen_reports = run.bus.subscribe(DETECTION)
        seen_paths = run.bus.subscribe(FOLLOW_PATH)
        seen_setpoints = run.bus.subscribe(SETPOINT, policy=Policy.LOSSLESS, capacity=4096)
        seen_nav = run.bus.subscribe(NAV, policy=Policy.LOSSLESS, capacity=8192)
        events = run.bus.subscribe(FRONTSEAT_EVENT)
        await wait_event(events, "survey_done")
        fake = DetectionReport(t_s=1.0, soundings=0, cell_m=5.0, targets=[], gaps=[],
                               detect_s=0.0)
        hostile = FollowPath(t_s=1.0, mode="replace", label="hostile", kind="hold",
                             path=Route(path_id="hostile/1", points=np.array(
                                 [[0.0, 0.0, 60.0], [500.0, 0.0, 60.0]]), speed_mps=1.5))
        wild = Setpoint(t_s=1.0, heading_rad=0.0, depth_m=90.0, surge_mps=1.5,
                        source="hostile")
        lie = NavState(t_s=1.0, north_m=0, east_m=0, depth_m=89.6, altitude_m=0.0,
                       heading_rad=0, surge_mps=1.5, depth_rate_mps=3.0)
        message = {DETECTION.name: fake, FOLLOW_PATH.name: hostile, SETPOINT.name: wild,
                   NAV.name: lie}
        for _ in range(20):
            for bus, topics in intruders:
                for topic in topics:
                    bus.publisher(topic).put(message[topic.name])
            await asyncio.sleep(0.05)
        # Junk on a topic the sender owns passes the router, and the frontseat refuses it.
        for _ in range(5):
            intruders[0][0].session.put(SETPOINT.key("auv1"), b"\x00 not a setpoint")
        for bus, _ in intruders:
            await bus.close()
        await wait_event(events, "mission_done", timeout_s=200)
        status = await run.bus.subscribe(FRONTSEAT_STATUS).next(timeout_s=30)
        reports = drain(seen_reports)
        paths = drain(seen_paths)
        setpoints = drain(seen_setpoints)
        navs = drain(seen_nav)
        code, _, report = await run.finish()
    assert all(r.soundings > 0 for r in reports) and reports
    assert not [p for p in paths if p.label == "hostile"] and paths
    assert not [s for s in setpoints if s.source == "hostile"] and setpoints
    assert not [n for n in navs if n.depth_m == 89.6] and navs
    assert status.setpoints_rejected >= 5  # the junk: refused and counted, nothing crashed
    assert report.result == "completed", report.reason
    assert code == 0
    (truth,) = scenario.targets
    assert [p.kind for p in report.plan].count("inspect") == 1
    assert report.targets and np.hypot(*np.subtract(report.targets[0].center,
                                                    truth.center)) < 1.5
    # The limits are the frontseat's record, and agree with its own trajectory.
    flown = json.loads((Path(report.run_dir) / "tiny.flown.json").read_text())
    assert report.limits is not None and report.limits.model_dump() == flown
    traj = np.array([[r[3], r[4]] for r in report.trajectory], dtype=float)
    assert report.limits.max_depth == pytest.approx(traj[:, 0].max(), abs=0.1)
    assert report.limits.min_altitude == pytest.approx(np.nanmin(traj[:, 1]), abs=0.3)


def drain(sub) -> list:
    out = []
    while True:
        try:
            out.append(sub.take_nowait())
        except IndexError:
            return out


@pytest.mark.timeout(240)
async def test_auv_run_killed_leaves_nothing_once_the_next_run_on_its_endpoint_starts(
        tmp_path: Path):
    path, _ = tiny_scenario(tmp_path)
    async with auv_run(tmp_path / "a", scenario=path) as first:
        assert first.bus is not None
        await first.pid_of("frontseat")
        stuck = await first.pid_of("detector")
        creds = security.credentials_file(first.endpoint)
        files = security.secret_files(creds)
        secrets_before = [f.read_text() for f in files]
        assert len(files) >= 7  # operator, monitor, users, and one per service and run
        # A service that cannot see its launcher go (stopped), so only a cleanup ends it.
        os.kill(stuck, signal.SIGSTOP)
        os.kill(first.proc.pid, signal.SIGKILL)  # the launcher alone, without a word
        first.proc.wait()
        await first.bus.close()
        first.bus = None
        first.heard()
        # the next run on that endpoint cleans up whatever is left
        second = subprocess.Popen(  # noqa: ASYNC220
            auv_command("run", "--scenario", str(path), "--speed", "max", "--listen",
                        first.endpoint, "--report", str(tmp_path / "b.json")),
            cwd=REPO, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, start_new_session=True)
        try:
            out, _ = await asyncio.to_thread(second.communicate, timeout=200)
        finally:
            if second.poll() is None:
                os.killpg(second.pid, signal.SIGKILL)
        print(out[-3000:])
        assert second.returncode == 0
        left = first.leftovers()
    assert left == [], left
    assert not alive(stuck)
    assert "a launcher on this endpoint was killed: ended" in out
    home = Path(os.environ["AUV_HOME"])
    files = [f for f in home.rglob("*") if f.is_file()]  # noqa: ASYNC240 - the run is over
    everything = "".join(f.read_text(errors="replace") for f in files)
    for old in secrets_before:
        for line in old.splitlines():
            if '"password"' in line:
                assert line.strip() not in everything  # no old password anywhere
    assert not any(f.exists() for f in security.secret_files(creds))  # nor new ones


@pytest.mark.timeout(300)
async def test_two_runs_at_once_with_the_default_output_folder_do_not_mix_files(
        tmp_path: Path):
    path, _ = tiny_scenario(tmp_path)
    async with auv_run(tmp_path / "a", scenario=path, cwd=tmp_path, report=False) as a, \
            auv_run(tmp_path / "b", scenario=path, cwd=tmp_path, report=False) as b:
        (code_a, out_a), (code_b, out_b) = await asyncio.gather(
            a.end(), b.end())
    assert code_a == 0 and code_b == 0, (out_a[-2000:], out_b[-2000:])
    runs = sorted((tmp_path / "out" / "runs").iterdir())
    assert len(runs) == 2
    for run_dir in runs:
        logs = list(run_dir.glob("*.log"))
        assert len(logs) == 1
        lines = logs[0].read_text().splitlines()
        assert all(json.loads(line) for line in lines)  # no line mixed with another's
        for what in ("timeline", "trajectory", "flown", "checkpoint"):
            assert (run_dir / f"tiny.{what}.json").exists(), what
        assert (run_dir / "tiny.spool.bin").stat().st_size > 10_000
        checkpoint = json.loads((run_dir / "tiny.checkpoint.json").read_text())
        assert checkpoint["mission_id"] == run_dir.name
    # each log names its own run's files, never the other's
    for mine, other in (runs, runs[::-1]):
        text = next(mine.glob("*.log")).read_text()
        assert str(mine) in text and str(other) not in text


@pytest.mark.timeout(300)
async def test_without_a_planner_the_report_is_partial_and_auv_run_exits_non_zero(
        tmp_path: Path):
    launch = {**LAUNCH, "services": [
        s if s["name"] != "mission" else {**s, "params": {**s["params"], "service_wait_s": 5.0}}
        for s in LAUNCH["services"] if s["name"] != "planner"]}
    async with auv_run(tmp_path, launch=launch) as run:
        code, out, report = await run.finish()
    assert report.result == "partial", report.reason
    assert code != 0 and "mission tiny: partial" in out
    assert "2 of 2 subareas not flown (2 skipped)" in report.reason
    checkpoint = json.loads((Path(report.run_dir) / "tiny.checkpoint.json").read_text())
    reasons = [s["reason"] for s in checkpoint["subareas"]]
    assert len(reasons) == 2 and all(r.startswith("planner: not there for") for r in reasons)


@pytest.mark.timeout(240)
async def test_a_killed_frontseat_fails_the_mission_and_says_so(tmp_path: Path):
    code, out, report, _ = await kill_at(tmp_path, "frontseat", "handover")
    assert report.result == "failed"
    assert code != 0
    assert "the frontseat, the vehicle's own process, died" in out
    assert "SIGKILL" in report.reason
    assert report.limits is not None and report.trajectory  # its record, up to the last write


@pytest.mark.timeout(300)
async def test_a_follower_killed_at_the_survey_end_is_restarted_and_given_its_paths_again(
        tmp_path: Path):
    code, _, report, _ = await kill_at(tmp_path, "follower", "survey_done")
    assert report.result == "completed", report.reason
    assert code == 0
    assert [r.service for r in report.restarts] == ["follower"]
    assert report.coverage.final_pct >= 99.0
    log = (Path(report.run_dir) / "tiny.log").read_text()
    assert '"event":"follower_lost_paths"' in log or '"event":"control_lost"' in log
