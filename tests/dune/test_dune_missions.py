"""Whole missions flown by LSTS DUNE's simulated LAUV, the real binary (`make test-dune`):
`auv run --frontseat dune` builds nothing here (make test-dune built DUNE first) and runs
each mission in its own private network namespace, so the two tests run side by side.

Nothing of DUNE is mocked, and the test never joins the mission's bus (it is inside that
namespace): it reads what the mission wrote, its report and its log, as an operator would.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from schemas.files import load_yaml
from schemas.frontseat import Mode
from schemas.report import MissionReport
from schemas.scenario import Scenario
from tests.conftest import REPO, auv_command, child_env, free_port, stop_group
from tests.integration.runtime.mission.test_mission import check_mission

pytestmark = [pytest.mark.dune, pytest.mark.timeout(900)]

SCENARIO_FILE = REPO / "scenarios" / "dune-small.yaml"
SCENARIO = load_yaml(Scenario, SCENARIO_FILE)
MISSION_WALL_S = 720  # real time: about 7 minutes of mission, DUNE's start, the end


def start(tmp: Path) -> subprocess.Popen:
    return subprocess.Popen(
        # Its own port, though in its own network: a launcher claims its endpoint on disk.
        auv_command("run", "--frontseat", "dune", "--scenario", str(SCENARIO_FILE),
                    "--report", str(tmp / "report.json"), "--plot", str(tmp / "map.png"),
                    "--listen", f"tcp/127.0.0.1:{free_port()}"),
        cwd=REPO, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, start_new_session=True)


def stop(proc: subprocess.Popen) -> str:
    """Whatever happened: the run and everything under it (DUNE too) stopped."""
    stop_group(proc, 60)
    return proc.stdout.read() if proc.stdout else ""


def run_log(tmp: Path) -> Path:
    """The services' log of the run under `tmp` (it appears once the run has begun)."""
    runs = sorted((tmp / "runs").glob("*/dune-small.log")) if (tmp / "runs").exists() else []
    return runs[-1] if runs else tmp / "runs" / "none"


def events(log: Path) -> Iterator[dict]:
    if log.exists():
        for line in log.read_text().splitlines():
            try:
                yield json.loads(line)
            except json.JSONDecodeError:
                continue  # a line being written


def wait_for(tmp: Path, proc: subprocess.Popen, what, timeout_s: float) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for rec in events(run_log(tmp)):
            if what(rec):
                return rec
        assert proc.poll() is None, "the run ended first"
        time.sleep(1.0)
    raise AssertionError(f"not seen within {timeout_s:g} s")


def frontseat_event(kind: str):
    return lambda rec: rec.get("event") == "frontseat_event" and rec.get("kind") == kind


def descendant(pid: int, name: str) -> int:
    """The pid of service `name` anywhere under process `pid` (the run re-enters itself in
    its namespace, so the launcher is a grandchild)."""
    children: dict[int, list[int]] = {}
    cmds: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmds[int(entry.name)] = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        children.setdefault(int(stat[stat.rindex(")") + 2:].split()[1]), []).append(
            int(entry.name))
    todo = [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if "runtime service" in cmds.get(child, "") and f"--name {name} " in cmds[child]:
                return child
            todo.append(child)
    raise AssertionError(f"no {name} service under {pid}")


def finish(proc: subprocess.Popen, tmp: Path) -> tuple[str, MissionReport]:
    proc.wait(MISSION_WALL_S)
    out = stop(proc)
    print(out[-4000:])
    return out, MissionReport.model_validate_json((tmp / "report.json").read_text())


def test_dune_flies_the_survey_and_the_backseat_inspects_and_fills(tmp_path: Path):
    proc = start(tmp_path)
    try:
        out, report = finish(proc, tmp_path)
    finally:
        stop(proc)
    assert proc.returncode == 0, out[-3000:]
    # The whole mission as ours is judged: completed, the handover met, the target found and
    # passed over at the clearance (within 2 m: DUNE's depth loop is its own), the gap filled
    # to 99 %, the vertical speed and altitude limits held on DUNE's own track.
    # DUNE's depth jumps by a decimetre from fix to fix: the vertical speed over 3 s.
    check_mission(report, SCENARIO, tmp_path, clearance_tolerance_m=2.0, rate_rows=3)
    assert report.trajectory_source == "estimate"  # DUNE knows no truth
    log = list(events(run_log(tmp_path)))
    survey = [r for r in log if r.get("event") == "frontseat_event" and r.get("kind") in
              ("survey_done", "control_granted")]
    # DUNE flew the survey (its plan reached the backseat maneuver)...
    assert survey[0]["kind"] == "survey_done" and "DUNE" in survey[0]["reason"]
    # ...and its FollowRefState showed it following our first Reference within the deadline.
    granted = survey[1]
    assert granted["kind"] == "control_granted" and "DUNE follows" in granted["reason"]
    assert granted["t_s"] - survey[0]["t_s"] <= SCENARIO.frontseat.handover_deadline
    modes = [e.mode for e in report.timeline]
    assert Mode.LOITER not in modes


def test_a_silent_backseat_is_timed_out_by_dune_and_takes_control_back(tmp_path: Path):
    proc = start(tmp_path)
    follower = None
    try:
        granted = wait_for(tmp_path, proc, frontseat_event("control_granted"), 420)
        follower = descendant(proc.pid, "follower")
        time.sleep(5.0)  # well into the backseat's part
        os.kill(follower, signal.SIGSTOP)
        stopped = time.monotonic()
        lost = wait_for(tmp_path, proc, frontseat_event("setpoint_timeout"), 120)
        lost_after_s = time.monotonic() - stopped
        os.kill(follower, signal.SIGCONT)
        out, report = finish(proc, tmp_path)
    finally:
        if follower is not None:
            try:
                os.kill(follower, signal.SIGCONT)  # never leave it stopped
            except ProcessLookupError:
                pass
        stop(proc)
    assert proc.returncode == 0, out[-3000:]
    assert report.result == "completed", report.reason
    # DUNE's own timeout fired (the FollowReference maneuver's, the handover deadline): after
    # its timeout of silence, plus the Reference period and DUNE's own second of slack.
    timeout_s = SCENARIO.frontseat.handover_deadline
    assert timeout_s - 1.0 <= lost_after_s <= timeout_s + 5.0, lost_after_s
    assert "timed out" in lost["reason"] and "DUNE" in lost["reason"]
    assert lost["t_s"] > granted["t_s"]
    # The handler asked again, the bridge restarted the maneuver, and control came back once.
    after = [e for e in report.timeline if e.t > lost["t_s"]]
    modes = [e.mode for e in report.timeline]
    assert modes.count(Mode.LOITER) == 1
    assert [e.mode for e in after][:1] == [Mode.BACKSEAT], report.timeline
    assert "after the request" in after[0].reason
    assert modes[-2:] == [Mode.SURFACE, Mode.ENDED]
    assert report.coverage.final_pct >= 99.0
    assert any(math.isfinite(p.length_m) for p in report.plan)
