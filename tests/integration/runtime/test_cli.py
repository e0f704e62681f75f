"""The `auv` command line: clear refusals, clean stops, logs on the bus, schema export."""

from __future__ import annotations

import asyncio
import json
import signal
import subprocess
from pathlib import Path

import pytest

from runtime.bus import Bus
from schemas.topics import LOG, TOPICS, message_types
from tests.conftest import REPO, auv_command, child_env, free_port, start_service, wait_present

pytestmark = pytest.mark.timeout(90)

SERVICES = "tests.helpers.services"


def run_auv(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(auv_command(*args), cwd=REPO, env=child_env(), capture_output=True,
                          text=True, timeout=timeout)


def one_line_error(res: subprocess.CompletedProcess) -> str:
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    return lines[0]


def test_bad_params_are_refused_before_anything_starts():
    res = run_auv("service", f"{SERVICES}:Ticker", "--param", "period_s=-1")
    assert res.returncode == 2
    line = one_line_error(res)
    assert "period_s" in line and "greater than 0" in line
    res = run_auv("service", f"{SERVICES}:Ticker", "--param", "perod_s=1")
    assert res.returncode == 2 and "perod_s: unknown field" in one_line_error(res)


def test_unknown_service_is_refused():
    res = run_auv("service", "no-such-service")
    assert res.returncode == 2
    assert "no service named 'no-such-service'" in one_line_error(res)


def test_no_router_gives_up_with_a_clear_error():
    res = run_auv("service", f"{SERVICES}:Echo", "--clock", "wall", "--connect",
                  f"tcp/127.0.0.1:{free_port()}", "--connect-timeout", "1")
    assert res.returncode == 3
    records = [json.loads(line) for line in res.stderr.splitlines()]
    assert records[-1]["event"] == "bus_unavailable"


def test_schemas_are_written_for_every_message_and_file(tmp_path: Path):
    res = run_auv("schemas", "--out", str(tmp_path))
    assert res.returncode == 0
    for msg in message_types():
        schema = json.loads((tmp_path / f"{msg.__name__}.schema.json").read_text())
        assert "schema_version" in schema["properties"]
        assert msg.SCHEMA in schema["$comment"]
    for name in ("scenario", "report", "timeline", "launch"):
        assert json.loads((tmp_path / f"{name}.file.schema.json").read_text())
    index = json.loads((tmp_path / "topics.json").read_text())
    assert {t["name"] for t in index["topics"]} == set(TOPICS)
    ping = json.loads((tmp_path / "MultibeamPing.schema.json").read_text())
    soundings = ping["properties"]["soundings"]
    assert soundings["properties"]["data"]["contentEncoding"] == "base64"


async def test_sigterm_stops_a_service_cleanly_and_logs_travel_on_the_bus(procs, endpoint,
                                                                           client: Bus):
    logs = client.subscribe(LOG, service="echo")
    proc = start_service(procs, endpoint, f"{SERVICES}:Echo", "--clock", "wall")
    await wait_present(client, "echo")
    started = None
    while started is None:
        rec = await logs.next(timeout_s=20)
        if rec.event == "service_started":
            started = rec
    assert started.service == "echo" and started.vehicle == "t1"
    assert started.fields["pid"] == proc.pid
    proc.send_signal(signal.SIGTERM)
    assert await asyncio.to_thread(proc.wait, 20) == 0
    stopped = None
    while stopped is None:
        rec = await logs.next(timeout_s=10)
        if rec.event == "service_stopped":
            stopped = rec
    assert stopped.fields["reason"] == "SIGTERM"
