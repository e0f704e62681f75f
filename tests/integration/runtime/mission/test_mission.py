"""Whole missions: `auv run` on every scenario, and the system watched live over the bus."""

from __future__ import annotations

import asyncio
import math
import os
import signal
import subprocess
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image
from shapely.geometry import Point, Polygon

from runtime.bus import Bus
from schemas.files import load_yaml
from schemas.frontseat import Mode
from schemas.report import MissionReport
from schemas.scenario import BoxTarget, Scenario
from schemas.topics import FRONTSEAT_EVENT, MISSION_STATUS
from scoring import score
from sim_frontseat.payload.world import World
from tests.conftest import REPO, auv_command, child_env, free_port, join_vehicle
from tests.helpers.timelines import differences, kept_for


def _perfect(path: Path) -> bool:
    """A scenario of the perfect ocean: still water, exact navigation, clean soundings."""
    s = load_yaml(Scenario, path)
    return s.ocean.still and s.navigation.perfect and not s.multibeam.outliers \
        and not s.multibeam.sound_speed_error


ALL_SCENARIOS = sorted((REPO / "scenarios").glob("*.yaml"))
SCENARIOS = [p for p in ALL_SCENARIOS if _perfect(p)]  # they keep their timelines (kept/)
OCEAN_SCENARIOS = [p for p in ALL_SCENARIOS if not _perfect(p)]  # judged in truth (scoring)


def run_auv(scenario: Path, tmp: Path, speed: float | str = 50, timeout_s: float = 400,
            launch: Path | None = None,
            sets: tuple[str, ...] = ()) -> tuple[subprocess.CompletedProcess, MissionReport]:
    tmp.mkdir(parents=True, exist_ok=True)
    report = tmp / "report.json"
    res = subprocess.run(
        auv_command("run", "--scenario", str(scenario), "--speed", str(speed), "--report",
                    str(report), "--plot", str(tmp / "map.png"), "--listen",
                    f"tcp/127.0.0.1:{free_port()}",
                    *(("--launch", str(launch)) if launch else ()),
                    *(a for text in sets for a in ("--set", text))),
        cwd=REPO, env=child_env(), capture_output=True, text=True, timeout=timeout_s)
    print(res.stdout[-4000:], res.stderr[-3000:])
    return res, MissionReport.model_validate_json(report.read_text())


class WatchedRun:
    """An `auv run` in the background, and a bus joined to its router."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.bus: Bus | None = None

    async def finish(self, timeout_s: float = 60) -> str:
        """Leave the bus and let the run end on its own; what it printed."""
        assert self.bus is not None
        await self.bus.close()
        self.bus = None
        out, _ = self.proc.communicate(timeout=timeout_s)
        return out


@asynccontextmanager
async def watched_auv_run(scenario: Path, report_file: Path) -> AsyncIterator[WatchedRun]:
    """`auv run` at speed 50 on its own port, watched over the bus as a monitor would; the
    bus is closed and the run's whole process group killed at the end if still there."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    proc = subprocess.Popen(  # noqa: ASYNC220 - started once; the test then waits on the bus
        auv_command("run", "--scenario", str(scenario), "--speed", "50", "--report",
                    str(report_file), "--listen", endpoint),
        cwd=REPO, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, start_new_session=True)
    run = WatchedRun(proc)
    try:
        run.bus = await join_vehicle(endpoint)
        yield run
    finally:
        if run.bus is not None:
            await run.bus.close()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def check_mission(report: MissionReport, scenario: Scenario, tmp: Path,
                  clearance_tolerance_m: float = 1.0, rate_rows: int = 1) -> None:
    """Everything design 5 asks of a mission, against the scenario's ground truth; passed over
    each target at the clearance within `clearance_tolerance_m`; the vertical speed from the
    trajectory's depths `rate_rows` rows apart (a frontseat whose depth is noisy needs more)."""
    v, ins = scenario.vehicle, scenario.inspection
    assert report.result == "completed", report.reason
    assert report.handover.met
    assert report.coverage.final_pct >= 99.0
    assert report.coverage.survey_pct < report.coverage.final_pct  # there were gaps to fill
    # The flown trajectory, from the report's own rows: within every limit.
    traj = np.array([[r[0], r[1], r[2], r[3], r[4] if r[4] is not None else np.nan]
                     for r in report.trajectory])
    assert traj[0, 0] < 2.0 and np.all(np.diff(traj[:, 0]) <= 1.2)  # 1 Hz, from the dive
    k = rate_rows
    rate = np.abs((traj[k:, 3] - traj[:-k, 3]) / (traj[k:, 0] - traj[:-k, 0]))
    assert rate.max() <= v.max_vertical_speed + 1e-6
    assert report.limits.max_vertical_speed <= v.max_vertical_speed + 1e-9
    assert np.nanmin(traj[:, 4]) >= v.min_altitude
    assert report.limits.min_altitude >= v.min_altitude
    assert traj[:, 3].max() <= v.max_depth
    # Every target found, and passed over at the clearance along its axis.
    world = World(scenario)
    for truth in scenario.targets:
        found = min(report.targets, key=lambda t: math.dist(t.center, truth.center))
        assert math.dist(found.center, truth.center) < 1.5, (found, truth)
        height = truth.size[2] if isinstance(truth, BoxTarget) else truth.height
        true_top = float(world.seabed_depth(*truth.center)) - height
        near = np.hypot(traj[:, 1] - truth.center[0], traj[:, 2] - truth.center[1]) < 3.0
        assert near.any(), f"never passed over the target at {truth.center}"
        assert (np.abs(traj[near, 3] - (true_top - ins.target_clearance)).min()
                <= clearance_tolerance_m)
    kinds = [p.kind for p in report.plan]
    assert kinds.count("inspect") >= len(scenario.targets) and "fill" in kinds
    png = (tmp / "map.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 50_000
    # A target in a gap the survey left is found by the fill, and the map says so; every
    # other one by the survey. Either way it is reported no earlier than the survey's end.
    end = report.handover.survey_end_t
    words = Image.open(tmp / "map.png").text["Description"]
    gaps = [Polygon(g.polygon) for g in report.gaps]
    for truth in scenario.targets:
        found = min(report.targets, key=lambda t: math.dist(t.center, truth.center))
        hidden = any(g.contains(Point(truth.center)) for g in gaps)
        assert found.found_in == ("fill" if hidden else "survey"), (found, truth, hidden)
        # At the survey's end at the earliest: a detector whose clock lags on a loaded host
        # stamps its survey report with the survey's end, the newest time it has heard.
        assert found.found_t >= end
        if hidden:
            assert found.found_t > end
        assert f"T{found.id} at" in words and (f"found in the {found.found_in}" in words)
        inspected = [p for p in report.plan if p.kind == "inspect"
                     and p.target_or_gap_id == found.id]
        assert len(inspected) == 1, report.plan  # once, never twice
    modes = [e.mode for e in report.timeline]
    assert modes[:4] == [Mode.DIVE, Mode.SURVEY, Mode.HANDOVER, Mode.BACKSEAT]
    assert modes[-2:] == [Mode.SURFACE, Mode.ENDED]
    # Where the vehicle believed it was, at the track's own times; a frontseat without the
    # truth (DUNE) has only that, and its track is it.
    assert [r[0] for r in report.navigation] == [r[0] for r in report.trajectory]
    if report.trajectory_source == "estimate":
        assert [list(r) for r in report.navigation] == [list(r[:3]) for r in report.trajectory]
    else:
        assert_surfaced_near(report, scenario)


def assert_surfaced_near(report: MissionReport, scenario: Scenario) -> None:
    """Ours comes up where the operator looks: within the loiter circle's diameter of where
    SURFACE began (design 4.4), in truth, a 1 Hz row's run allowed either end."""
    v = scenario.vehicle
    assert report.timeline[-2].mode is Mode.SURFACE
    began = min(report.trajectory, key=lambda r: abs(r[0] - report.timeline[-2].t))
    radius = max(scenario.frontseat.loiter_radius, v.min_turn_radius)
    assert math.dist(began[1:3], report.trajectory[-1][1:3]) <= 2 * radius + 2 * v.speed


@pytest.mark.timeout(420)
@pytest.mark.parametrize("scenario_file", SCENARIOS, ids=lambda p: p.stem)
def test_auv_run_completes_every_scenario(scenario_file: Path, tmp_path: Path):
    scenario = load_yaml(Scenario, scenario_file)
    # As fast as the lockstep allows: speed 50 and 10 are flown in test_lockstep.
    res, report = run_auv(scenario_file, tmp_path, speed="max")
    assert res.returncode == 0
    assert report.scenario == scenario.name
    check_mission(report, scenario, tmp_path)
    assert "completed" in res.stdout and "map:" in res.stdout
    # The same mission as before the change that last meant to change none (kept/: the
    # frontseat's modes within half a second, the same targets, the same subareas).
    assert not (changed := differences(kept_for(scenario.name), report)), changed


def navigation_model_error_m(report: MissionReport, scenario: Scenario) -> np.ndarray:
    """How far each navigation row is from where the scenario's own error model puts it: the
    estimate's consistent part is the map (1 + s) R(b) of the true displacement since the
    dive, so what is left is the random walk alone."""
    traj = np.array([r[:3] for r in report.trajectory])
    nav = np.array(report.navigation)
    s = scenario.navigation.velocity_scale_error
    b = math.radians(scenario.navigation.heading_bias)
    # Headings are clockwise from north: in [north, east] a bias b turns north towards east.
    m = (1 + s) * np.array([[math.cos(b), -math.sin(b)], [math.sin(b), math.cos(b)]])
    moved = (traj[:, 1:3] - traj[0, 1:3]) @ m.T + traj[0, 1:3]
    return np.hypot(*(nav[:, 1:3] - moved).T)


@pytest.mark.timeout(420)
@pytest.mark.parametrize("scenario_file", OCEAN_SCENARIOS, ids=lambda p: p.stem)
def test_in_the_real_ocean_every_target_is_found_again_and_inspected_in_truth(
        scenario_file: Path, tmp_path: Path):
    """The navigation drifts as the scenario says; each target is looked for again before its
    pass and the log says where it was seen; scored against the truth, every target is found
    and inspected within 2 m, with no false detection, coverage of at least 99 % and the limits
    kept (scoring/)."""
    scenario = load_yaml(Scenario, scenario_file)
    res, report = run_auv(scenario_file, tmp_path, speed="max")
    assert res.returncode == 0, report.reason
    sc = score(report, scenario)
    assert sc.passed, sc.reasons
    assert all(t.inspected and t.pass_distance_m <= 2.0 for t in sc.targets)
    # Navigation and truth differ, by the model the scenario gives and by no more than its
    # random walk could add (four of its sigmas over the whole mission).
    t_end = report.trajectory[-1][0]
    assert [r[0] for r in report.navigation] == [r[0] for r in report.trajectory]
    gap = np.hypot(*(np.array(report.navigation)[:, 1:3]
                     - np.array([r[1:3] for r in report.trajectory])).T)
    assert gap.max() > 0.5
    walk = navigation_model_error_m(report, scenario)
    assert walk.max() <= 4 * scenario.navigation.random_walk * math.sqrt(t_end) + 0.5
    # Every target looked for again, and the log says where each was seen.
    assert all(t.relocation is not None for t in report.targets), report.targets
    log = next(tmp_path.glob("runs/*/*.log")).read_text()
    seen = [t for t in report.targets if t.relocation.seen]
    assert log.count('"target_relocated"') == len(seen) >= 1
    assert report.drift is not None
    assert report.drift.updates == len([t for t in seen if t.relocation.shift is not None])
    assert_surfaced_near(report, scenario)


def tiny_scenario(tmp: Path) -> tuple[Path, Scenario]:
    """A mission of about six minutes: one lane, a sonar-off gap in it, and one box."""
    data = {
        "name": "tiny", "seed": 2, "start": [-40.0, 30.0],
        "seabed": {"depth": 30.0, "roughness": 0.05},
        "targets": [{"kind": "box", "center": [20.0, 32.0], "size": [8.0, 4.0, 2.0],
                     "yaw": 10.0}],
        "survey": {"area": [[0, 0], [0, 60], [80, 60], [80, 0]], "depth": 8.0,
                   "lane_spacing": 60.0, "sonar_off": [[60.0, 80.0]]},
        "frontseat": {"mission_timeout": 2400.0},
        "inspection": {"target_clearance": 10.0},
    }
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump(data))
    return path, Scenario.model_validate(data)


@pytest.mark.timeout(180)
async def test_the_whole_system_live_and_a_killed_mission_handler_carries_on(tmp_path: Path):
    """`auv run` as processes, watched over the bus like a monitor would; the mission handler
    is killed mid-mission and its restart carries on from its checkpoint."""
    path, _ = tiny_scenario(tmp_path)
    report_file = tmp_path / "report.json"
    async with watched_auv_run(path, report_file) as run:
        assert run.bus is not None
        events = run.bus.subscribe(FRONTSEAT_EVENT)
        status = run.bus.subscribe(MISSION_STATUS)
        seen: list[str] = []
        killed = False
        async with asyncio.timeout(150):
            while True:
                ev = await events.next(timeout_s=120)
                seen.append(ev.kind)
                if ev.kind == "control_granted" and not killed:
                    # let it plan and start flying, then kill it hard
                    while (await status.next(timeout_s=30)).subareas_total == 0:
                        pass
                    pid = _child_service(run.proc.pid, "mission")
                    os.kill(pid, signal.SIGKILL)
                    killed = True
                if ev.mode is Mode.ENDED:
                    break
        out = await run.finish()
    print(out[-4000:])
    assert killed
    assert seen.index("handover") < seen.index("control_granted") < seen.index("mission_done")
    report = MissionReport.model_validate_json(report_file.read_text())
    assert report.result == "completed"
    assert report.coverage.final_pct >= 99.0
    # the restarted handler did not start over: each subarea was flown, none was skipped
    assert "skipped" not in report.reason
    assert report.run_dir is not None and Path(report.run_dir).parent == tmp_path / "runs"
    log = (Path(report.run_dir) / "tiny.log").read_text()
    assert '"event":"resuming"' in log


def _child_service(parent: int, name: str) -> int:
    """The pid of service `name` started by the launcher `parent` (another test's launcher,
    on another port, has its own)."""
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        ppid = int(stat[stat.rindex(")") + 2:].split()[1])
        if ppid == parent and "runtime service" in cmd and f"--name {name} " in cmd:
            return int(entry.name)
    raise AssertionError(f"no {name} service under launcher {parent}")
