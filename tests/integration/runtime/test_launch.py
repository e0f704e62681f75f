"""`auv launch`: services as supervised processes, restarts, and a clean stop."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml

from tests.conftest import REPO, auv_command, child_env, free_port

pytestmark = pytest.mark.timeout(120)

SERVICES = "tests.helpers.services"


def alive(pid: int) -> bool:
    """True while the process exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


class LaunchLog:
    """Reads the launcher's JSON lines as they come."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.records: list[dict] = []
        self._pos = 0

    def poll(self) -> None:
        with self.path.open() as f:
            f.seek(self._pos)
            for line in f:
                if not line.endswith("\n"):
                    break
                self._pos += len(line.encode())
                try:
                    self.records.append(json.loads(line))
                except ValueError:
                    pass

    def wait(self, pred, timeout_s: float = 30.0) -> dict:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.poll()
            for r in self.records:
                if pred(r):
                    return r
            time.sleep(0.1)
        raise AssertionError(f"not seen in {timeout_s} s; last records: {self.records[-10:]}")

    def events(self, name: str) -> list[dict]:
        self.poll()
        return [r for r in self.records if r.get("event") == name]


@contextmanager
def launched(tmp_path: Path, *services: dict) -> Iterator[tuple[subprocess.Popen, LaunchLog]]:
    """`auv launch` of these services (launch-file entries) on a free port, and its log. At
    the end the launcher's group is killed if it is still up, and then any service it spawned
    that is (each runs in a group of its own)."""
    spec = {"vehicle": "t1", "router": {"listen": [f"tcp/127.0.0.1:{free_port()}"]},
            "services": list(services)}
    path = tmp_path / "launch.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "launch.log"
    proc = subprocess.Popen(auv_command("launch", str(path)), cwd=REPO, env=child_env(),
                            stdin=subprocess.DEVNULL, stdout=out.open("w"),
                            stderr=subprocess.STDOUT, start_new_session=True)
    log = LaunchLog(out)
    try:
        yield proc, log
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for r in log.events("service_spawned"):
            if alive(r["pid"]):
                os.kill(r["pid"], signal.SIGKILL)


@pytest.fixture
def launcher(tmp_path: Path):
    try:
        with launched(
            tmp_path,
            {"name": "clockmaster", "service": f"{SERVICES}:ClockMaster",
             "params": {"speed": 20}, "clock": "wall"},
            {"name": "ticker", "service": f"{SERVICES}:Ticker", "params": {"period_s": 5}},
            {"name": "echo", "service": f"{SERVICES}:Echo", "clock": "wall",
             "restart": "always", "restart_delay_s": 0.2},
        ) as (proc, log):
            yield proc, log
    finally:
        print((tmp_path / "launch.log").read_text()[-6000:])


def test_launch_restarts_a_killed_service_and_stops_everything(launcher):
    proc, log = launcher
    for name in ("clockmaster", "ticker", "echo"):
        log.wait(lambda r, n=name: r.get("event") == "service_up" and r.get("instance") == n)
    spawned = {r["instance"]: r["pid"] for r in log.events("service_spawned")}
    assert set(spawned) == {"clockmaster", "ticker", "echo"}
    assert all(alive(pid) for pid in spawned.values())

    os.kill(spawned["echo"], signal.SIGKILL)
    restarted = log.wait(
        lambda r: r.get("event") == "service_spawned" and r.get("instance") == "echo"
        and r["pid"] != spawned["echo"]
    )
    assert alive(restarted["pid"])
    log.wait(lambda r: r.get("event") == "service_restarting" and r.get("instance") == "echo")
    ups = lambda: [r for r in log.events("service_up") if r.get("instance") == "echo"]  # noqa: E731
    log.wait(lambda r: len(ups()) >= 2)
    # the others were left alone
    assert alive(spawned["clockmaster"]) and alive(spawned["ticker"])

    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=60) == 0
    pids = [r["pid"] for r in log.events("service_spawned")]
    assert len(pids) == 4
    assert not any(alive(pid) for pid in pids)
    order = [r["instance"] for r in log.events("service_stopping")]
    assert order == ["echo", "ticker", "clockmaster"]
    # each stopped on SIGINT, cleanly
    ended = log.events("service_ended")
    assert [r["instance"] for r in ended] == order
    assert all(r["exit_code"] == 0 for r in ended)


def test_services_stop_when_the_launcher_is_killed(launcher):
    proc, log = launcher
    for name in ("clockmaster", "ticker", "echo"):
        log.wait(lambda r, n=name: r.get("event") == "service_up" and r.get("instance") == n)
    pids = [r["pid"] for r in log.events("service_spawned")]
    os.kill(proc.pid, signal.SIGKILL)  # the launcher alone, no chance to clean up
    proc.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(alive(p) for p in pids):
        time.sleep(0.2)
    assert not any(alive(p) for p in pids)


def test_bad_launch_file_names_the_field(tmp_path: Path):
    path = tmp_path / "bad.yaml"
    path.write_text("services:\n  - {name: a, service: x, restart: sometimes}\n")
    res = subprocess.run(auv_command("launch", str(path)), cwd=REPO, env=child_env(),
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2
    assert "services[0].restart" in res.stderr
    assert "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_a_service_deaf_to_ctrl_c_says_where_it_is_stuck(tmp_path: Path):
    """Its stacks, dumped at the launcher's asking before SIGTERM, name the call its event
    loop is stuck in; and it is stopped all the same."""
    with launched(tmp_path, {"name": "stuck", "service": f"{SERVICES}:Stuck", "clock": "wall",
                             "stop_timeout_s": 2.0}) as (proc, log):
        log.wait(lambda r: r.get("event") == "service_ready" and r.get("service") == "stuck")
        time.sleep(1.0)  # into its call
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(60) == 0
    lines = [r.get("line", "") for r in log.events("output") if r.get("service") == "stuck"]
    assert any("hang_in_a_call" in line for line in lines), log.path.read_text()[-3000:]
    slow = [r["signal"] for r in log.events("service_stop_slow")]
    assert slow[0] == "SIGINT"


def test_a_service_whose_loop_stalls_says_where_while_it_is_stalled(tmp_path: Path):
    """A call that holds the event loop for 7 s: with no signal sent, the stacks come out
    during the stall and name the call; once the loop is back, it says how long it was away,
    and it still stops on Ctrl-C."""
    with launched(tmp_path, {"name": "stall", "service": f"{SERVICES}:Stall", "clock": "wall",
                             "params": {"stall_s": 7.0}}) as (proc, log):
        stalled = log.wait(lambda r: r.get("event") == "loop_stalled", timeout_s=60)
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(60) == 0
    assert 6.0 <= stalled["away_s"] <= 9.0  # a 1 s sleep, held for 7 s
    mine = [r for r in log.records if r.get("service") == "stall"]
    dumped = [k for k, r in enumerate(mine) if "block_the_loop" in r.get("line", "")]
    assert dumped and dumped[0] < mine.index(stalled), log.path.read_text()[-3000:]
    assert not log.events("service_stop_slow")


def test_a_service_stopped_and_continued_says_so_and_not_that_it_stalled(tmp_path: Path):
    """SIGSTOP for 6.5 s, then SIGCONT: the loop was away, but not stuck in a call."""
    with launched(tmp_path, {"name": "echo", "service": f"{SERVICES}:Echo",
                             "clock": "wall"}) as (proc, log):
        started = log.wait(lambda r: r.get("event") == "service_started"
                           and r.get("service") == "echo")
        log.wait(lambda r: r.get("event") == "service_ready" and r.get("service") == "echo")
        os.kill(started["pid"], signal.SIGSTOP)
        time.sleep(6.5)
        os.kill(started["pid"], signal.SIGCONT)
        resumed = log.wait(lambda r: r.get("event") == "process_resumed")
        time.sleep(1.5)  # a loop_stalled would come within a check or two
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(60) == 0
    assert resumed["away_s"] >= 6.5
    assert not log.events("loop_stalled")
