"""`auv replay`: a recording sent again, the same bytes on the same keys in the same order,
paced as it was heard (or `speed` times faster), through each topic's own publisher (so
retained topics are retained again)."""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import structlog

from runtime.bus import Bus
from runtime.tools.recording import read, topic_of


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
