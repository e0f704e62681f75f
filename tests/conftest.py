"""Fixtures for tests that start real processes and a real Zenoh router on loopback.

Every router gets its own free port; every process started here is in its own process group
and is killed, group and all, when the test ends, pass or fail.
"""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import AsyncIterator, Iterator
from pathlib import Path

import pytest
from hypothesis import Phase, settings

from runtime.bus import Bus, BusConfig

REPO = Path(__file__).resolve().parent.parent

# A failing property test is reported with the example that failed, unshrunk: shrinking calls
# the test hundreds of times, and hypothesis takes pytest-timeout's error for one more failure,
# so a slow test could shrink on for many minutes past its timeout. HYPOTHESIS_PROFILE=shrink
# (as when debugging one test) shrinks as usual.
# No deadline either: tests do not time things (a busy host would fail them, not the code).
settings.register_profile("suite", deadline=None,
                          phases=[Phase.explicit, Phase.reuse, Phase.generate])
settings.register_profile("shrink", deadline=None)
# `make test-fast` (--hypothesis-profile=fast): the suite's settings, and the expensive property
# tests draw fewer examples (tests/helpers/budget.py says which and how many).
settings.register_profile("fast", parent=settings.get_profile("suite"))
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "suite"))
# Credentials files of the routers the tests start go here, not into the user's ~/.auv.
os.environ.setdefault("AUV_HOME", tempfile.mkdtemp(prefix="auv-test-home-"))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Each test is marked by its folder: tests/unit (no bus, no process) or
    tests/integration (real processes, a real router); `make test-fast` runs the first."""
    for item in items:
        kind = Path(str(item.path)).relative_to(REPO / "tests").parts[0]
        if kind in ("unit", "integration"):
            item.add_marker(kind)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def auv_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "runtime", *args]


class Processes:
    """Processes a test started; all stopped (and their groups killed) at teardown."""

    def __init__(self, logdir: Path) -> None:
        self.logdir = logdir
        self.started: list[tuple[subprocess.Popen, Path]] = []

    def start(self, *args: str, name: str) -> subprocess.Popen:
        log = self.logdir / f"{name}-{len(self.started)}.log"
        proc = subprocess.Popen(
            auv_command(*args),
            cwd=REPO,
            env=child_env(),
            stdin=subprocess.DEVNULL,
            stdout=log.open("w"),
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.started.append((proc, log))
        return proc

    def log_of(self, proc: subprocess.Popen) -> str:
        for p, log in self.started:
            if p is proc:
                return log.read_text(errors="replace")
        raise KeyError(proc.pid)

    def stop_all(self) -> None:
        for proc, _ in reversed(self.started):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                    proc.wait(timeout=5)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    pass
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()

    def dump(self) -> None:
        for proc, log in self.started:
            text = log.read_text(errors="replace")
            print(f"----- {log.name} (pid {proc.pid}, exit {proc.returncode}) -----")
            print(text[-4000:])


def stop_group(proc: subprocess.Popen, within_s: float = 30.0) -> None:
    """A process started in its own session, and all under it, stopped: Ctrl-C first, and
    SIGKILL for whatever is still there after `within_s`."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(within_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture
def procs(tmp_path: Path) -> Iterator[Processes]:
    p = Processes(tmp_path)
    try:
        yield p
    finally:
        p.stop_all()
        p.dump()  # shown by pytest only when the test failed


@pytest.fixture
def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


@pytest.fixture
async def router(endpoint: str) -> AsyncIterator[Bus]:
    bus = await Bus.open(BusConfig(mode="router", listen=(endpoint,)), "t1")
    try:
        yield bus
    finally:
        await bus.close()


@pytest.fixture
async def client(router: Bus, endpoint: str) -> AsyncIterator[Bus]:
    bus = await Bus.open(BusConfig(mode="client", connect=(endpoint,)), "t1")
    try:
        yield bus
    finally:
        await bus.close()


def start_service(procs: Processes, endpoint: str, spec: str, *extra: str,
                  name: str | None = None) -> subprocess.Popen:
    instance = name or spec.rsplit(":", 1)[-1].lower()
    return procs.start(
        "service", spec, "--connect", endpoint, "--vehicle", "t1", "--name", instance, *extra,
        name=instance,
    )


async def wait_present(bus: Bus, *names: str, timeout_s: float = 20.0) -> None:
    """Wait until every named service holds its liveliness token: it has declared what it
    reads and serves, so that whatever `bus` sends it from now on reaches it."""
    missing = await bus.wait_for_presence(names, timeout_s)
    if missing:
        raise TimeoutError(f"not present after {timeout_s:g} s: {', '.join(missing)}")


async def join_vehicle(endpoint: str, role: str = "service", *, within_s: float = 30.0) -> Bus:
    """A client of a router that `auv run` or `auv launch` opened, as `role` (service or
    monitor), once its credentials file is written and the router accepts it."""
    from runtime import security
    from runtime.bus import BusError

    path = security.credentials_file(endpoint)
    deadline = time.monotonic() + within_s
    while not path.exists():
        if time.monotonic() > deadline:
            raise AssertionError(f"no credentials for {endpoint} after {within_s:g} s")
        await asyncio.sleep(0.1)
    identity = security.identity(security.load(path), role, path)
    while True:
        try:
            return await Bus.open(BusConfig(connect=(endpoint,), connect_timeout_s=1.0,
                                            extra=security.client_config(identity)), "auv1")
        except BusError as exc:
            if time.monotonic() > deadline:
                raise AssertionError(f"cannot join {endpoint}: {exc}") from None
            await asyncio.sleep(0.2)
