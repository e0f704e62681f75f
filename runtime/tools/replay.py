"""`auv replay`: a recording sent again, the same bytes on the same keys in the same order,
paced as it was heard (or `speed` times faster), through each topic's own publisher (so
retained topics are retained again)."""

from __future__ import annotations

import asyncio
import signal
import sys
import time
from collections.abc import Awaitable, Callable
from pathlib import Path

import structlog

from runtime.bus import Bus
from runtime.tools.recording import read, topic_of
from schemas.files import FileError

BRIDGE_STOP_WALL_S = 10.0  # the bridge gets to stop on SIGINT before it is killed


async def replay(bus: Bus, path: str | Path, *, speed: float = 1.0) -> int:
    """Publish a recording; the number of messages sent."""
    log = structlog.get_logger("replay")
    sent = skipped = 0
    start_wall = time.monotonic()
    first_ns: int | None = None
    for rec in read(path):
        vehicle = rec.key.split("/")[1] if rec.key.count("/") >= 2 else bus.vehicle
        topic = topic_of(rec.key, vehicle)
        if topic is None:
            skipped += 1
            continue
        if first_ns is None:
            first_ns = rec.log_time_ns
        due = start_wall + (rec.log_time_ns - first_ns) / 1e9 / speed
        delay = due - time.monotonic()
        await asyncio.sleep(max(delay, 0.0))  # yields even when behind: others still run
        bus.publisher(topic, key=rec.key, block=True).put_encoded(rec.payload)
        sent += 1
    log.info("replay_done", path=str(path), messages=sent, skipped=skipped,
             wall_s=round(time.monotonic() - start_wall, 2))
    return sent


async def replay_with_bridge(bus: Bus, path: str | Path, *, speed: float, bridge: list[str],
                             before: Callable[[], Awaitable[object]] | None = None) -> int:
    """`auv replay --foxglove`: the replay with `auv foxglove` (the command `bridge`) beside
    it, serving before the first message goes (it subscribes before it listens) and, once
    all has gone, the last state until Ctrl-C or SIGTERM. The bridge runs supervised: it ends
    with this process, however that ends. 0, or 1 when the bridge ended by itself."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    signals = (signal.SIGINT, signal.SIGTERM)
    for sig in signals:
        loop.add_signal_handler(sig, stop.set)
    proc = await asyncio.create_subprocess_exec(
        *bridge, stdin=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE)
    assert proc.stderr is not None
    try:
        if not await _serving(proc.stderr):
            await proc.wait()
            raise FileError(f"auv foxglove beside the replay ended at once "
                            f"(exit {proc.returncode})")

        async def play() -> None:
            if before is not None:
                await before()
            n = await replay(bus, path, speed=speed)
            print(f"replayed {n} messages from {path}; serving the last of it to Foxglove "
                  f"until Ctrl-C", file=sys.stderr)

        async with asyncio.TaskGroup() as tg:
            tasks = [tg.create_task(_relay(proc.stderr)), tg.create_task(play())]
            ended, stopped = tg.create_task(proc.wait()), tg.create_task(stop.wait())
            await asyncio.wait([ended, stopped], return_when=asyncio.FIRST_COMPLETED)
            for t in (*tasks, ended, stopped):
                t.cancel()
        if proc.returncode is not None and not stop.is_set():
            print(f"auv replay: the Foxglove bridge ended (exit {proc.returncode})",
                  file=sys.stderr)
            return 1
        return 0
    finally:
        for sig in signals:
            loop.remove_signal_handler(sig)
        if proc.returncode is None:
            proc.send_signal(signal.SIGINT)
            try:
                await asyncio.wait_for(proc.wait(), BRIDGE_STOP_WALL_S)
            except TimeoutError:
                proc.kill()
                await proc.wait()


async def _serving(log: asyncio.StreamReader) -> bool:
    """Read the bridge's log up to its `foxglove_serving` line; False if it ends first."""
    async for line in log:
        if b'"foxglove_serving"' in line:
            return True
        _pass_on(line)
    return False


async def _relay(log: asyncio.StreamReader) -> None:
    """The bridge's warnings and errors, to our stderr; the rest read and dropped (a pipe
    nobody reads would stop the bridge once full)."""
    async for line in log:
        _pass_on(line)


def _pass_on(line: bytes) -> None:
    if b'"level":"warning"' in line or b'"level":"error"' in line:
        sys.stderr.write(line.decode(errors="replace"))
