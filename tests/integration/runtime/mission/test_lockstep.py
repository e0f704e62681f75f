"""Never losing control by accident: whole missions on a busy host, a stopped follower, a
slow planner, and the same story at every speed."""

from __future__ import annotations

import asyncio
import json
import math
import os
import signal
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

from schemas.frontseat import Mode
from schemas.health import Health
from schemas.report import MissionReport
from schemas.topic import Policy
from schemas.topics import FRONTSEAT_EVENT, HEALTH, SETPOINT
from tests.conftest import REPO
from tests.helpers.hogs import cpu_hogs
from tests.integration.runtime.mission.test_mission import (
    check_mission,
    run_auv,
    tiny_scenario,
    watched_auv_run,
)

GRACE_S = 0.5  # the frontseat's lockstep grace (its default)


def newest(sub):
    """The newest message a latest-only subscription holds (None: none came)."""
    out = None
    while True:
        try:
            out = sub.take_nowait()
        except IndexError:
            return out


def modes(report: MissionReport) -> list[Mode]:
    return [e.mode for e in report.timeline]


@pytest.mark.soak
@pytest.mark.timeout(420)
def test_under_two_cpu_hogs_small_box_at_speed_50_never_loiters(tmp_path: Path):
    with cpu_hogs(2):
        res, report = run_auv(REPO / "scenarios" / "small-box.yaml", tmp_path, speed=50)
    assert res.returncode == 0, res.stdout[-2000:]
    assert report.result == "completed", report.reason
    assert Mode.LOITER not in modes(report), report.timeline
    assert report.handover.met


@pytest.mark.timeout(300)
def test_the_same_story_at_speed_10_50_and_max(tmp_path: Path):
    """The same mission, whatever the pace. Speed 10 leaves the CPU mostly idle, so it flies
    beside the other two, which fly one after the other (three at once on two cores would
    test the host; the soak suite loads it on purpose)."""
    path, scenario = tiny_scenario(tmp_path)

    def fly(*speeds: str) -> dict:
        return {s: run_auv(path, tmp_path / f"speed-{s}", speed=s) for s in speeds}

    with ThreadPoolExecutor(2) as pool:
        slow, fast = pool.submit(fly, "10"), pool.submit(fly, "50", "max")
        results = {**slow.result(), **fast.result()}
    reports = {s: report for s, (_, report) in results.items()}
    base = reports["10"]
    for speed, (res, report) in results.items():
        assert res.returncode == 0
        check_mission(report, scenario, tmp_path / f"speed-{speed}")
        assert modes(report) == modes(base), (speed, report.timeline)
        for a, b in zip(report.timeline, base.timeline, strict=True):
            assert abs(a.t - b.t) <= 0.5, (speed, a, b)
        assert len(report.targets) == len(base.targets)
        for t, u in zip(report.targets, base.targets, strict=True):
            assert math.dist(t.center, u.center) < 0.5
        assert [p.kind for p in report.plan if p.kind != "transit"] == \
            [p.kind for p in base.plan if p.kind != "transit"]
    assert reports["max"].timings.real_time_factor > reports["10"].timings.real_time_factor


@pytest.mark.timeout(300)
def test_a_slow_first_plan_is_held_with_circles_and_control_is_kept(tmp_path: Path):
    path, _ = tiny_scenario(tmp_path)
    launch = yaml.safe_load((REPO / "launch" / "default.yaml").read_text())
    delay_s = 8.0  # wall: at real time while it computes, 12 m of the hold, many times over
    for svc in launch["services"]:
        if svc["name"] == "planner":
            svc["params"] = {**svc.get("params", {}), "first_delay_s": delay_s}
    launch_file = tmp_path / "slow-planner.yaml"
    launch_file.write_text(yaml.safe_dump(launch))
    res, report = run_auv(path, tmp_path / "out", speed=50, launch=launch_file)
    assert res.returncode == 0, res.stdout[-2000:]
    assert report.result == "completed", report.reason
    assert Mode.LOITER not in modes(report), report.timeline
    assert report.timings.first_plan_s is not None and report.timings.first_plan_s >= delay_s
    # The hold was extended by a circle that comes back where the first plan starts.
    circles = [p for p in report.plan if p.kind == "transit" and len(p.path) > 10
               and math.dist(p.path[0], p.path[-1]) < 1e-3]
    assert circles, [(p.kind, p.length_m) for p in report.plan]
    assert all(p.length_m > 2 * math.pi * 20 for p in circles)
    log = (Path(report.run_dir) / "tiny.log").read_text()
    assert '"event":"hold_extended"' in log


@pytest.mark.timeout(240)
async def test_a_stopped_follower_loses_control_and_gets_it_back_once(tmp_path: Path):
    path, scenario = tiny_scenario(tmp_path)
    timeout_s = scenario.frontseat.setpoint_timeout
    report_file = tmp_path / "report.json"
    pid = None
    try:
        async with watched_auv_run(path, report_file) as run:
            assert run.bus is not None
            events = run.bus.subscribe(FRONTSEAT_EVENT)
            # Only the newest: a lossless stream left unread would hold up the test's session.
            setpoints = run.bus.subscribe(SETPOINT, policy=Policy.LATEST, capacity=1)
            health = run.bus.subscribe(HEALTH, service="follower")
            follower: Health = await health.next(timeout_s=60)
            pid = follower.pid
            async with asyncio.timeout(200):
                while (await events.next(timeout_s=120)).kind != "control_granted":
                    pass
                await asyncio.sleep(1.0)  # wall: well into the backseat's part
                os.kill(pid, signal.SIGSTOP)
                stopped_wall = time.monotonic()
                while (ev := await events.next(timeout_s=60)).kind != "setpoint_timeout":
                    pass
                lost_wall = time.monotonic() - stopped_wall
                last_sent = newest(setpoints)
                os.kill(pid, signal.SIGCONT)
                after = []
                while (ev2 := await events.next(timeout_s=120)).mode is not Mode.ENDED:
                    after.append(ev2.kind)
            out = await run.finish()
    finally:
        if pid is not None:
            try:
                os.kill(pid, signal.SIGCONT)  # never leave it stopped, whatever happened
            except ProcessLookupError:
                pass
    print(out[-3000:])
    assert last_sent is not None and last_sent.nav_t_s is not None
    # In mission time the timeout is the scenario's; in wall time one grace more, then the
    # timeout at real time (a lapsed backseat is given its real seconds), a second of slack.
    assert ev.t_s - last_sent.nav_t_s <= timeout_s + 0.5
    assert lost_wall <= GRACE_S + timeout_s + 1.0
    assert after.count("control_granted") == 1, after
    assert "setpoint_timeout" not in after and "deadline_missed" not in after
    report = MissionReport.model_validate_json(report_file.read_text())
    assert report.result == "completed", report.reason
    assert report.timings.lockstep_lapses >= 1
    assert json.loads(report.model_dump_json())["timings"]["lockstep_waits"] >= 1
