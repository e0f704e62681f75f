"""The remote monitor, read-only access, recording and replay, and the topic tools."""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import subprocess
from collections import defaultdict
from pathlib import Path

import pytest
import yaml

from runtime import security
from runtime.bus import Bus, BusConfig, BusError, QueryFailed, RefuseQuery
from runtime.tools.recording import read
from schemas.detection import DetectionReport
from schemas.frontseat import FrontseatCommand, Mode
from schemas.monitor import MonitorSnapshot
from schemas.nav import NavState, Setpoint
from schemas.planning import PlanRequest, Pose, VehicleLimits
from schemas.topics import (
    DETECTION,
    FRONTSEAT_COMMAND,
    FRONTSEAT_EVENT,
    FRONTSEAT_STATUS,
    HEALTH,
    NAV,
    PLAN,
    SETPOINT,
    Policy,
)
from tests.conftest import (
    REPO,
    auv_command,
    child_env,
    free_port,
    join_vehicle,
    stop_group,
)
from tests.helpers.watched import WATCHED

pytestmark = pytest.mark.timeout(180)

SMALL = WATCHED


def scenario_file(tmp: Path, **frontseat) -> Path:
    data = {**SMALL, "frontseat": {**SMALL["frontseat"], **frontseat}}
    path = tmp / "watched.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def start(*args: str, log: Path) -> subprocess.Popen:
    return subprocess.Popen(auv_command(*args), cwd=REPO, env=child_env(),
                            stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


stop = stop_group


async def test_a_monitor_attached_mid_mission_shows_what_was_published(tmp_path: Path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    # At speed 25 the inspection lasts some 16 s of wall time, long enough for a monitor
    # process to start and listen on a loaded machine, and the frontseat's setpoint timeout
    # (3 s) is 120 ms of wall time, more than a loaded machine's pause of the follower.
    run = start("run", "--scenario", str(scenario_file(tmp_path)), "--speed", "25",
                "--listen", endpoint, "--report", str(tmp_path / "report.json"),
                log=tmp_path / "run.log")
    watcher = None
    try:
        watcher = await join_vehicle(endpoint, "monitor")
        detections = watcher.subscribe(DETECTION)
        navs = watcher.subscribe(NAV, policy=Policy.LOSSLESS, capacity=100_000)
        statuses = watcher.subscribe(FRONTSEAT_STATUS)
        report: DetectionReport = await detections.next(timeout_s=120)
        seen_nav: dict[float, NavState] = {}

        async def keep_nav() -> None:
            async for n in navs:
                seen_nav[round(n.t_s, 1)] = n

        keeper = asyncio.create_task(keep_nav())
        # mid-mission: the backseat is flying its extension
        proc = await asyncio.create_subprocess_exec(
            *auv_command("monitor", "--connect", endpoint, "--once", "--json"),
            cwd=REPO, env=child_env(), stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.PIPE)
        out, err = await asyncio.wait_for(proc.communicate(), 60)
        status = await statuses.next(timeout_s=10)
        keeper.cancel()
        assert proc.returncode == 0, err.decode()
        snap = MonitorSnapshot.model_validate_json(out)
        assert snap.mode is status.mode is Mode.BACKSEAT
        assert snap.nav is not None
        published = seen_nav[round(snap.nav.t_s, 1)]
        assert snap.nav.north_m == pytest.approx(published.north_m, abs=0.01)
        assert snap.nav.east_m == pytest.approx(published.east_m, abs=0.01)
        assert snap.nav.depth_m == pytest.approx(published.depth_m, abs=0.01)
        assert [t.center_m for t in snap.targets] == [t.center_m for t in report.targets]
        assert [g.area_m2 for g in snap.gaps] == [g.area_m2 for g in report.gaps]
        crew = {"frontseat", "detector", "planner", "follower", "mission"}
        assert crew <= {s.name for s in snap.services if s.alive}
        assert all(s.state == "running" for s in snap.services if s.name in crew)
        assert snap.mission is not None and snap.mission.subareas_total >= 1
        # The frontseat's events, though they happened before it attached, newest last.
        kinds = [e.kind for e in snap.events]
        assert kinds.index("handover") < kinds.index("control_granted")
        assert snap.events[-1].mode is Mode.BACKSEAT
        # against its published JSON Schema too: every required field is there
        schema_dir = tmp_path / "schemas"
        await asyncio.to_thread(subprocess.run, auv_command("schemas", "--out", str(schema_dir)),
                                cwd=REPO, env=child_env(), check=True, capture_output=True)
        schema = json.loads((schema_dir / "monitor-snapshot.file.schema.json").read_text())
        assert set(schema["required"]) <= set(json.loads(out))
    finally:
        if watcher is not None:
            await watcher.close()
        stop(run)


async def test_the_monitor_identity_cannot_command_and_bad_credentials_are_refused(
        tmp_path: Path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    launch_file = tmp_path / "launch.yaml"
    params = {"scenario_file": str(scenario_file(tmp_path)), "speed": 50}
    launch_file.write_text(yaml.safe_dump({
        "vehicle": "auv1", "router": {"listen": [endpoint]},
        "services": [{"name": "frontseat", "service": "frontseat", "params": params}]}))
    launcher = start("launch", str(launch_file), log=tmp_path / "launch.log")
    async with await join_vehicle(endpoint, "monitor") as watcher, \
            await join_vehicle(endpoint, "service") as crew:
        try:
            # A second launcher on the same endpoint is refused and leaves the first's
            # credentials alone: its services keep joining.
            path = security.credentials_file(endpoint)
            files = security.secret_files(path)
            before = [f.read_bytes() for f in files]
            second = await asyncio.to_thread(
                subprocess.run, auv_command("launch", str(launch_file)), cwd=REPO,
                env=child_env(), capture_output=True, text=True, timeout=60)
            assert second.returncode != 0 and "already listens" in second.stderr
            assert [f.read_bytes() for f in files] == before
            await _monitor_cannot_command(endpoint, watcher, crew)
        finally:
            stop(launcher)
    gone = security.credentials_file(endpoint)  # the passwords go with the router
    assert not gone.exists() and not security.monitor_file(gone).exists()


async def _monitor_cannot_command(endpoint: str, watcher: Bus, crew: Bus) -> None:
    events = crew.subscribe(FRONTSEAT_EVENT)
    health = crew.subscribe(HEALTH, service="frontseat")
    # The monitor would serve plans too, if it could (it never answers: a query that reached
    # it would time out instead of finding nobody).
    watcher.queryable(PLAN)
    handover = None
    while handover is None:
        ev = await events.next(timeout_s=120)
        handover = ev if ev.kind == "handover" else None
    # Everything the monitor sends during the handover window is dropped by the router.
    for _ in range(40):
        watcher.publisher(SETPOINT).put(
            Setpoint(t_s=handover.t_s, heading_rad=0.0, depth_m=12.0, surge_mps=1.5))
        watcher.publisher(FRONTSEAT_COMMAND).put(
            FrontseatCommand(t_s=handover.t_s, kind="mission_done"))
        await asyncio.sleep(0.01)
    after = await events.next(timeout_s=30)
    assert after.kind == "deadline_missed" and after.mode is Mode.LOITER
    for _ in range(10):
        rec = await health.next(timeout_s=5)
        rows = {c.key: c for c in rec.topics if c.direction == "in"}
        if SETPOINT.key("auv1") in rows:
            break
    assert rows[SETPOINT.key("auv1")].messages == 0  # never reached the frontseat
    assert sum(rows[SETPOINT.key("auv1")].rejected.values()) == 0
    assert rows[FRONTSEAT_COMMAND.key("auv1")].messages == 0
    req = PlanRequest(request_id="x", start=Pose(north_m=0, east_m=0, depth_m=5,
                                                 heading_rad=0),
                      goal=Pose(north_m=90, east_m=0, depth_m=5, heading_rad=0),
                      limits=VehicleLimits(speed_mps=1.5, min_turn_radius_m=15,
                                           max_vertical_speed_mps=0.3, min_altitude_m=4,
                                           max_depth_m=100), budget_s=0.2)
    with pytest.raises(QueryFailed) as err:
        await crew.query(PLAN, req, timeout_s=3)
    assert err.value.reason == "no_queryable"  # the monitor's queryable never existed
    # Nor may the monitor ask the vehicle's services anything: a plan request is a command.
    asked: list[str] = []

    async def planner(request: PlanRequest):
        asked.append(request.request_id)
        raise RefuseQuery("no_path", "a test planner")

    async with asyncio.TaskGroup() as tg:
        serving = tg.create_task(crew.queryable(PLAN).serve(planner))
        with pytest.raises(QueryFailed) as err:
            await crew.query(PLAN, req, timeout_s=3)
        assert err.value.reason == "no_path" and asked == ["x"]  # the crew's reaches it
        with pytest.raises(QueryFailed) as err:
            await watcher.query(PLAN, req.model_copy(update={"request_id": "m"}),
                                timeout_s=0.5)
        assert err.value.reason != "no_path" and asked == ["x"]  # the monitor's never does
        serving.cancel()
    # The operator's identity is obeyed: control asked back, then taken by a setpoint.
    crew.publisher(FRONTSEAT_COMMAND).put(FrontseatCommand(t_s=after.t_s,
                                                           kind="request_control"))
    asked = await events.next(timeout_s=30)
    assert asked.kind == "control_requested" and asked.mode is Mode.LOITER
    crew.publisher(SETPOINT).put(Setpoint(t_s=after.t_s, heading_rad=0.0, depth_m=12.0,
                                          surge_mps=1.5))
    granted = await events.next(timeout_s=30)
    assert granted.kind == "control_granted"
    # A wrong password is refused, and so is a made-up user.
    for identity in (security.Identity(user="monitor", password="x" * 24),
                     security.Identity(user="intruder", password="y" * 24)):
        with pytest.raises(BusError):
            await Bus.open(BusConfig(connect=(endpoint,), connect_timeout_s=1.0,
                                     extra=security.client_config(identity)), "auv1")


def test_listening_beyond_loopback_needs_tls(tmp_path: Path):
    res = subprocess.run(auv_command("run", "--scenario", str(scenario_file(tmp_path)),
                                     "--listen", f"tcp/0.0.0.0:{free_port()}"),
                         cwd=REPO, env=child_env(), capture_output=True, text=True, timeout=60)
    assert res.returncode != 0
    assert "needs TLS" in res.stdout + res.stderr
    # Routers without authentication do not listen beyond loopback at all.
    for cmd in (("frontseat", "--scenario", str(scenario_file(tmp_path))),
                ("replay", str(tmp_path / "watched.yaml"))):
        res = subprocess.run(auv_command(*cmd, "--listen", f"tcp/0.0.0.0:{free_port()}"),
                             cwd=REPO, env=child_env(), capture_output=True, text=True,
                             timeout=60)
        assert res.returncode == 2 and "loopback only" in res.stderr, res.stderr


def make_tls(tmp: Path) -> tuple[Path, Path, Path]:
    """A CA and a router certificate it signed, for 127.0.0.1: (ca, cert, key)."""
    if shutil.which("openssl") is None:
        pytest.skip("needs the openssl command to make test certificates")

    def ssl(*args: str) -> None:
        subprocess.run(["openssl", *args], cwd=tmp, check=True, capture_output=True)

    ssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem",
        "-days", "1", "-subj", "/CN=test vehicle CA")
    ssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "router.key", "-out", "router.csr",
        "-subj", "/CN=localhost")
    (tmp / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n"
                                 "basicConstraints=CA:FALSE\n")
    ssl("x509", "-req", "-in", "router.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
        "-CAcreateserial", "-out", "router.pem", "-days", "1", "-extfile", "ext.cnf")
    return tmp / "ca.pem", tmp / "router.pem", tmp / "router.key"


async def test_a_monitor_elsewhere_attaches_over_tls_with_the_monitor_file(tmp_path: Path):
    ca, cert, key = make_tls(tmp_path)
    plain, tls = f"tcp/127.0.0.1:{free_port()}", f"tls/127.0.0.1:{free_port()}"
    launch_file = tmp_path / "launch.yaml"
    params = {"scenario_file": str(scenario_file(tmp_path)), "speed": 5}
    launch_file.write_text(yaml.safe_dump({
        "vehicle": "auv1", "router": {"listen": [plain, tls]},
        "services": [{"name": "frontseat", "service": "frontseat", "params": params}]}))
    launcher = start("launch", str(launch_file), "--tls-cert", str(cert), "--tls-key", str(key),
                     log=tmp_path / "launch.log")
    try:
        # Once the frontseat flies, a snapshot has its position: the vehicle's state is
        # retained, so one monitor run sees it, however late it attaches.
        async with await join_vehicle(plain, "monitor") as watcher:
            await watcher.subscribe(NAV).next(timeout_s=60)
        full = security.credentials_file(plain)
        # What an operator carries to another host: the monitor's file, and the CA.
        carried = tmp_path / "carried.json"
        shutil.copy(security.monitor_file(full), carried)
        assert oct(security.monitor_file(full).stat().st_mode & 0o777) == "0o600"
        assert "service" not in json.loads(carried.read_text())
        elsewhere = {**child_env(), "AUV_HOME": str(tmp_path / "elsewhere")}

        def monitor(*extra: str) -> subprocess.CompletedProcess:
            return subprocess.run(
                auv_command("monitor", "--connect", tls, "--once", "--json",
                            "--connect-timeout", "3", *extra),
                cwd=REPO, env=elsewhere, capture_output=True, text=True, timeout=60)

        res = await asyncio.to_thread(monitor, "--credentials", str(carried),
                                      "--tls-ca", str(ca))
        assert res.returncode == 0, res.stderr
        snap = MonitorSnapshot.model_validate_json(res.stdout)
        assert snap.nav is not None and snap.mode is not None
        # Without the credentials the router refuses it, TLS or not.
        refused = await asyncio.to_thread(monitor, "--tls-ca", str(ca))
        assert refused.returncode != 0
        # The monitor's file cannot run a service.
        svc = await asyncio.to_thread(
            subprocess.run, auv_command("service", "planner", "--connect", plain,
                                        "--credentials", str(carried)),
            cwd=REPO, env=elsewhere, capture_output=True, text=True, timeout=60)
        assert svc.returncode != 0 and "cannot run a service" in svc.stderr
    finally:
        stop(launcher)


def per_key(path: Path) -> dict[str, list[bytes]]:
    seqs: dict[str, list[bytes]] = defaultdict(list)
    for rec in read(path):
        seqs[rec.key].append(rec.payload)
    return seqs


async def test_a_recorded_mission_replays_the_same_messages_in_the_same_order(tmp_path: Path):
    first = tmp_path / "first.mcap"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    launch_file = tmp_path / "launch.yaml"
    params = {"scenario_file": str(scenario_file(tmp_path, mission_timeout=250.0)),
              "speed": 50, "wait_for": ["recorder"]}
    launch_file.write_text(yaml.safe_dump({
        "vehicle": "auv1", "router": {"listen": [endpoint]},
        "services": [{"name": "recorder", "service": "recorder", "params": {"out": str(first)}},
                     {"name": "frontseat", "service": "frontseat", "params": params,
                      "ends_launch": True, "restart": "never"}]}))
    launcher = start("launch", str(launch_file), log=tmp_path / "launch.log")
    assert await asyncio.to_thread(launcher.wait, 120) == 0
    original = per_key(first)
    assert len(original[NAV.key("auv1")]) > 1000 and original["auv/auv1/multibeam/ping"]

    # Replay it into a router of its own, with a second recorder listening.
    second = tmp_path / "second.mcap"
    endpoint2 = f"tcp/127.0.0.1:{free_port()}"
    replay = start("replay", str(first), "--listen", endpoint2, "--speed", "4",
                   "--wait-for", "again", log=tmp_path / "replay.log")
    # It replays once the recorder is up, which joins as soon as the replay's router listens.
    recorder = start("record", "--out", str(second), "--connect", endpoint2, "--name", "again",
                     log=tmp_path / "record.log")
    assert await asyncio.to_thread(replay.wait, 120) == 0
    await asyncio.sleep(1.0)
    stop(recorder)
    # Not a recording, or one cut short (a recorder killed mid-write): one line, or what
    # was there before the cut.
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(3000))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(first.read_bytes()[: first.stat().st_size // 2])
    assert 0 < sum(1 for _ in read(cut)) < sum(len(v) for v in original.values())
    res = await asyncio.to_thread(
        subprocess.run,
        auv_command("replay", str(junk), "--listen", f"tcp/127.0.0.1:{free_port()}"),
        cwd=REPO, env=child_env(), capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "not an MCAP recording" in res.stderr
    assert "Traceback" not in res.stderr
    again = per_key(second)
    assert set(again) == set(original)
    for key, payloads in original.items():
        assert again[key] == payloads, key  # same count, same bytes, same order


async def test_topics_echo_prints_decoded_messages(tmp_path: Path, procs):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    procs.start("frontseat", "--scenario", str(scenario_file(tmp_path)), "--speed", "5",
                "--listen", endpoint, name="frontseat")
    # It joins as soon as the frontseat's router listens, however long that takes.
    res = await asyncio.to_thread(
        subprocess.run, auv_command("topics", "echo", "nav", "--connect", endpoint,
                                    "--count", "3", "--connect-timeout", "30"),
        cwd=REPO, env=child_env(), capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    lines = [json.loads(line) for line in res.stdout.splitlines()]
    assert len(lines) == 3
    for line in lines:
        assert line["key"] == "auv/auv1/nav" and line["type"] == "NavState"
        NavState.model_validate(line["msg"])
    ts = [line["msg"]["t_s"] for line in lines]
    assert ts == sorted(ts)
    listing = await asyncio.to_thread(
        subprocess.run, auv_command("topics", "list", "--connect", endpoint, "--seconds", "1"),
        cwd=REPO, env=child_env(), capture_output=True, text=True, timeout=60)
    assert "auv/auv1/nav" in listing.stdout and "msg/s" in listing.stdout
