"""The Foxglove bridge on a live mission, seen through an independent client of the Foxglove
WebSocket protocol; the scene recorded beside the raw messages, checked against Foxglove's
published schemas; and a recording served again."""

from __future__ import annotations

import asyncio
import json
import math
import signal
import socket
import subprocess
from pathlib import Path

import pytest
import websockets
import yaml
from mcap.reader import make_reader

from runtime import cli, commands, plugins
from runtime.bus import Bus, BusConfig
from runtime.tools import scene as sc
from schemas.detection import DetectionReport
from schemas.files import FileError
from schemas.foxglove import SceneUpdate
from schemas.geodesy import LocalFrame
from schemas.log import LogRecord
from schemas.nav import NavState, Setpoint
from schemas.report import MissionReport
from schemas.topics import DETECTION, LOG, NAV, SETPOINT, Policy
from tests.conftest import REPO, Processes, auv_command, child_env, free_port, join_vehicle
from tests.helpers import foxglove_schemas
from tests.helpers.foxglove_ws import SUBPROTOCOL, FoxgloveClient
from tests.helpers.scene_messages import every_message_type
from tests.helpers.watched import WATCHED

pytestmark = pytest.mark.timeout(300)

ORIGIN = (41.185, -8.7062)
ON_A_MAP = {**WATCHED, "origin": list(ORIGIN)}  # the monitor's mission, on a map
LIVE = [sc.DETECTION, sc.POSE, sc.FIX, sc.NAV_PLOT, sc.SURVEY, sc.TF, sc.SEABED]


def cubes_of(update: dict) -> dict[int, tuple[float, float]]:
    return {int(e["id"].split(":")[1]): (e["cubes"][0]["pose"]["position"]["x"],
                                          e["cubes"][0]["pose"]["position"]["y"])
            for e in update["entities"] if e["id"].startswith("target:")}


def targets_of(report: DetectionReport) -> dict[int, tuple[float, float]]:
    return {t.id: tuple(t.center_m) for t in report.targets}


def stop(proc: subprocess.Popen, within_s: float = 20.0) -> int:
    proc.send_signal(signal.SIGINT)
    return proc.wait(within_s)


async def test_foxglove_shows_the_live_mission_and_its_recording(tmp_path: Path,
                                                                 procs: Processes):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    scenario = tmp_path / "watched.yaml"
    scenario.write_text(yaml.safe_dump(ON_A_MAP))
    recording, report_file = tmp_path / "mission.mcap", tmp_path / "report.json"
    run = procs.start("run", "--scenario", str(scenario), "--speed", "25", "--listen", endpoint,
                      "--report", str(report_file), "--record", str(recording), "--scene",
                      name="run")
    watcher = await join_vehicle(endpoint, "monitor", within_s=120)
    crew = await join_vehicle(endpoint, "service")
    client = slow = None
    try:
        reports = watcher.subscribe(DETECTION)
        navs = watcher.subscribe(NAV, policy=Policy.LOSSLESS, capacity=100_000)
        seen: dict[float, NavState] = {}
        detections: list[DetectionReport] = [await reports.next(timeout_s=180)]

        async def keep() -> None:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(navs.feed(lambda n: seen.__setitem__(round(n.t_s, 3), n)))
                tg.create_task(reports.feed(detections.append))

        keeper = asyncio.create_task(keep())
        # The bridge joins late, once the survey is done: all it shows of the survey, the
        # seabed and the targets came before it.
        port = free_port()
        bridge = procs.start("foxglove", "--connect", endpoint, "--port", str(port),
                             name="foxglove")
        client = await FoxgloveClient.connect(f"ws://127.0.0.1:{port}", within_s=60)
        reader = asyncio.create_task(client.handle())
        # A client that subscribes to everything and never reads, with a small socket buffer:
        # it must slow nobody. (What this short mission sends, about a megabyte, still fits
        # the kernel's buffers on loopback, so the server's backlog for it is not reached
        # here: what is shown is that the other client's stream stays on time.)
        sock = socket.socket()
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sock.connect(("127.0.0.1", port))
        slow = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                        max_queue=1, max_size=2**30, sock=sock)
        await client.wait_for_channels(*sc.CHANNELS)
        await slow.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": k + 1, "channelId": c["id"]} for k, c in enumerate(client.channels.values())]}))
        assert "clientPublish" not in client.server_info["capabilities"]
        await client.subscribe(*LIVE)

        await check_the_scene_at_once(client, detections)
        await check_the_vehicle_fix_by_fix(client, seen)
        check_the_vehicle_frames(client, seen)
        await check_the_bridge_puts_nothing(endpoint, crew)

        returncode = await asyncio.to_thread(run.wait, 240)
        assert returncode == 0, procs.log_of(run)
        # The slow client held nobody up: poses kept coming to the other until the end.
        for _ in range(100):
            if client.on(sc.NAV_PLOT)[-1].message["t_s"] >= max(seen) - 5.0:
                break
            await asyncio.sleep(0.1)
        assert client.on(sc.NAV_PLOT)[-1].message["t_s"] >= max(seen) - 5.0
        assert len(client.on(sc.POSE)) > 100
        assert stop(bridge) == 0
        keeper.cancel()
        reader.cancel()
    finally:
        for ws in (client.ws if client else None, slow):
            if ws is not None:
                await ws.close()
        await watcher.close()
        await crew.close()

    final = MissionReport.model_validate_json(report_file.read_text())
    assert final.result == "completed"
    check_the_recorded_scene(recording, final)
    await check_the_recording_served_again(procs, recording, final)


async def check_the_scene_at_once(client: FoxgloveClient,
                                  detections: list[DetectionReport]) -> None:
    """The scene as it stands, without waiting for anything new to happen."""
    _, update = await client.first(sc.DETECTION, within_s=10)
    assert any(cubes_of(update.message) == targets_of(r) for r in detections), (
        update.message, detections)
    assert cubes_of(update.message), "the box was found by the survey"
    _, survey = await client.first(sc.SURVEY, within_s=10)
    area = next(e for e in survey.message["entities"] if e["id"] == "survey:area")
    assert [(p["x"], p["y"]) for p in area["lines"][0]["points"]] == [
        tuple(map(float, c)) for c in ON_A_MAP["survey"]["area"]]
    _, seabed = await client.first(sc.SEABED, within_s=10)
    depths = [p["z"] for p in seabed.message["entities"][0]["triangles"][0]["points"]]
    assert min(depths) > 25.0 and max(depths) < 35.0  # a 30 m seabed


async def check_the_vehicle_fix_by_fix(client: FoxgloveClient,
                                       seen: dict[float, NavState]) -> None:
    """The vehicle where the navigation says, fix by fix (a pose and the plot of one fix
    share their log time; the plot carries the fix's mission time)."""
    frame = LocalFrame.from_degrees(*ORIGIN)
    checked = after = 0
    while checked < 20:
        after, plot = await client.first(sc.NAV_PLOT, after=after + 1, within_s=30)
        t = round(plot.message["t_s"], 3)
        same = {r.topic: r.message for r in client.received
                if r.log_time_ns == plot.log_time_ns}
        if t not in seen or sc.POSE not in same or sc.FIX not in same:
            continue  # the bridge sends the newest of each: this one's pose was newer
        n = seen[t]
        pos = same[sc.POSE]["pose"]["position"]
        assert math.dist((pos["x"], pos["y"], pos["z"]),
                         (n.north_m, n.east_m, n.depth_m)) <= 0.1
        fix = same[sc.FIX]
        back = frame.to_local(math.radians(fix["latitude"]), math.radians(fix["longitude"]))
        assert math.dist(back, (n.north_m, n.east_m)) <= 0.1
        assert fix["altitude"] == pytest.approx(-n.depth_m)
        assert fix["heading"] == pytest.approx(n.heading_rad)
        checked += 1


def check_the_vehicle_frames(client: FoxgloveClient, seen: dict[float, NavState]) -> None:
    """What the 3D panel draws the vehicle by: its frame in `ned`, which sits in `map`."""
    tfs = client.on(sc.TF)
    assert any(r.message["child_frame_id"] == "ned" and r.message["parent_frame_id"] == "map"
               for r in tfs)
    plots = {r.log_time_ns: r.message["t_s"] for r in client.on(sc.NAV_PLOT)}
    matched = 0
    for r in tfs:
        t = plots.get(r.log_time_ns)
        if r.message["child_frame_id"] != "vehicle" or t is None or round(t, 3) not in seen:
            continue
        n, tr = seen[round(t, 3)], r.message["translation"]
        assert r.message["parent_frame_id"] == "ned"
        assert math.dist((tr["x"], tr["y"], tr["z"]), (n.north_m, n.east_m, n.depth_m)) <= 0.1
        matched += 1
    assert matched >= 10


async def check_the_bridge_puts_nothing(endpoint: str, crew: Bus) -> None:
    """The bridge's identity (the monitor's, which `auv foxglove` joins with) cannot put
    anything on the vehicle's keys: neither a setpoint nor a log record reaches a subscriber
    that hears the crew's own log record, sent beside them."""
    bridge_bus = await Bus.open(BusConfig(connect=(endpoint,), extra=commands.client_security(
        "monitor", endpoint)), "auv1")
    heard: list[Setpoint] = []
    logs: list[LogRecord] = []
    setpoints = crew.subscribe(SETPOINT, policy=Policy.LOSSLESS, capacity=10_000)
    records = crew.subscribe(LOG, policy=Policy.LOSSLESS, capacity=10_000, service="check")

    def record(who: str) -> LogRecord:
        return LogRecord(service="check", vehicle="auv1", level="info", event=who,
                         wall="2026-12-17T00:00:00Z")

    listening = [asyncio.create_task(setpoints.feed(heard.append)),
                 asyncio.create_task(records.feed(logs.append))]
    try:
        for _ in range(20):
            bridge_bus.publisher(SETPOINT).put(Setpoint(
                t_s=1.0, heading_rad=0.0, depth_m=5.0, surge_mps=1.0, source="foxglove"))
            bridge_bus.publisher(LOG, service="check").put(record("bridge"))
            crew.publisher(LOG, service="check").put(record("crew"))
            await asyncio.sleep(0.05)
        for _ in range(100):  # until the crew's own records are all in
            if sum(r.event == "crew" for r in logs) == 20:
                break
            await asyncio.sleep(0.1)
    finally:
        for t in listening:
            t.cancel()
        await bridge_bus.close()
    assert sum(r.event == "crew" for r in logs) == 20
    assert not [r for r in logs if r.event == "bridge"]
    assert not [s for s in heard if s.source == "foxglove"]


def check_the_recorded_scene(recording: Path, final: MissionReport) -> None:
    """The recording holds the same scene, each message in Foxglove's own schemas."""
    counts: dict[str, int] = {}
    last_detection = None
    with recording.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if not channel.topic.startswith("/"):
                continue  # the vehicle's own keys, recorded raw
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            data = json.loads(message.data)
            assert schema.name == sc.CHANNELS[channel.topic].SCHEMA_NAME
            if schema.name.startswith("foxglove."):  # each, against the published schema
                foxglove_schemas.check(schema.name, data)
            if channel.topic == sc.DETECTION:
                last_detection = data
    assert set(counts) == set(sc.CHANNELS)
    assert cubes_of(last_detection) == {t.id: tuple(t.center) for t in final.targets}


async def check_the_recording_served_again(procs: Processes, recording: Path,
                                           final: MissionReport) -> None:
    """Once the recording has all been sent, a client that comes then sees how the mission
    ended; SIGTERM ends the replay and its bridge."""
    port = free_port()
    replay = procs.start("replay", str(recording), "--speed", "20", "--listen",
                         f"tcp/127.0.0.1:{free_port()}", "--foxglove", str(port), name="replay")
    for _ in range(600):
        if "serving the last of it" in procs.log_of(replay):
            break
        assert replay.poll() is None, procs.log_of(replay)
        await asyncio.sleep(0.1)
    else:
        raise AssertionError(f"the replay did not end: {procs.log_of(replay)}")
    again = await FoxgloveClient.connect(f"ws://127.0.0.1:{port}", within_s=10)
    reader = asyncio.create_task(again.handle())
    try:
        await again.subscribe(sc.DETECTION, sc.POSE)
        _, upd = await again.first(sc.DETECTION, within_s=10)
        assert cubes_of(upd.message) == {t.id: tuple(t.center) for t in final.targets}
        _, pose = await again.first(sc.POSE, within_s=10)
        end = final.trajectory[-1]  # [t, north, east, depth, ...]: on the surface
        pos = pose.message["pose"]["position"]
        assert math.dist((pos["x"], pos["y"]), (end[1], end[2])) < 2.0
    finally:
        reader.cancel()
        await again.close()
    replay.send_signal(signal.SIGTERM)  # as a service manager stops it
    assert replay.wait(30) == 0
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=5).close()


def test_every_well_known_message_passes_foxgloves_published_schema():
    out = every_message_type()
    drawn = {channel for channel, _ in out}
    assert drawn == set(sc.CHANNELS)  # the small mission above says something on each
    for channel, msg in out:
        kind = type(msg)
        assert kind is sc.CHANNELS[channel]
        if kind.SCHEMA_NAME.startswith("foxglove."):
            foxglove_schemas.check(kind.SCHEMA_NAME, msg.model_dump(mode="json"))
    # The check has teeth: a field Foxglove requires, taken away, fails it.
    update = next(m for c, m in out if isinstance(m, SceneUpdate) and m.entities)
    broken = update.model_dump(mode="json")
    del broken["entities"][0]["frame_locked"]
    with pytest.raises(foxglove_schemas.jsonschema.ValidationError):
        foxglove_schemas.check("foxglove.SceneUpdate", broken)


def test_the_bridge_joins_as_the_monitor(monkeypatch: pytest.MonkeyPatch):
    """The identity `auv foxglove` joins with is the monitor's, whom the router lets publish
    nothing (the live test shows that identity's setpoints never arrive)."""
    roles: list[str] = []

    def joining(args, role: str):
        roles.append(role)
        raise FileError("stop before joining")

    monkeypatch.setattr(cli, "client_bus", joining)
    assert cli.main(["foxglove", "--port", str(free_port())]) == 2
    assert roles == ["monitor"]
    assert plugins.load("foxglove").observer  # no health, no presence, no log on the bus


def test_foxglove_listens_on_loopback_unless_told(tmp_path: Path):
    res = subprocess.run(auv_command("foxglove", "--host", "0.0.0.0", "--port", "0"),
                         cwd=REPO, env=child_env(), capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "--expose" in res.stderr, res.stderr
    res = subprocess.run(auv_command("foxglove", "--ws-tls-cert", str(tmp_path / "none.pem")),
                         cwd=REPO, env=child_env(), capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "go together" in res.stderr, res.stderr
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        res = subprocess.run(auv_command("foxglove", "--port", str(port)), cwd=REPO,
                             env=child_env(), capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "cannot listen" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr
    res = subprocess.run(auv_command("foxglove", "--port", "70000"), cwd=REPO,
                         env=child_env(), capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "not a port" in res.stderr, res.stderr
