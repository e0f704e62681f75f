"""`auv topics list | echo TOPIC | hz TOPIC`: what is on a vehicle's bus, and how often.

They join read-only (the monitor's identity) and decode with the topic table, so what they
print is what the services see.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time
from collections import Counter
from typing import IO, Any

import numpy as np

from runtime.bus import Bus
from runtime.tools.recording import topic_of
from schemas.topics import QUERIES, TOPICS, Policy, Topic


class UnknownTopic(Exception):
    pass


def find_topic(name: str, vehicle: str) -> tuple[Topic, dict[str, str]]:
    """A topic by its table name (`nav`, `health`) or by a concrete key; the key's parts."""
    if name in TOPICS:
        return TOPICS[name], {}
    topic = topic_of(name, vehicle)
    if topic is None:
        names = ", ".join(sorted(TOPICS))
        raise UnknownTopic(f"no topic {name!r}: give a name ({names}) or a key")
    keys = topic.pattern.split("/")
    parts = {k[1:-1]: v for k, v in zip(keys, name.split("/"), strict=True)
             if k.startswith("{") and k != "{vehicle}"}
    return topic, parts


def _short(value: Any) -> Any:
    """Arrays as a short description, unless asked for in full."""
    if isinstance(value, np.ndarray):
        return f"<array {list(value.shape)} {value.dtype}>"
    if isinstance(value, dict):
        return {k: _short(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_short(v) for v in value]
    return value


async def list_topics(bus: Bus, seconds: float, out: IO[str] = sys.stdout) -> int:
    counts: Counter[str] = Counter()
    sub = bus.subscribe_raw()

    try:
        async with asyncio.timeout(seconds):
            async for s in sub:
                counts[s.key] += 1
    except TimeoutError:
        pass
    def here(pattern: str) -> str:
        return pattern.replace("{vehicle}", bus.vehicle)

    out.write(f"{'name':18s} {'key':34s} {'type':16s} {'policy':9s} retained\n")
    for t in TOPICS.values():
        out.write(f"{t.name:18s} {here(t.pattern):34s} {t.type.__name__:16s} {t.policy.value:9s} "
                  f"{t.retained or '-'}\n")
    for q in QUERIES.values():
        out.write(f"{q.name:18s} {here(q.pattern):34s} {q.request.__name__ + '?':16s} query\n")
    out.write(f"\nheard in {seconds:g} s on auv/{bus.vehicle}/**:\n")
    for key, n in sorted(counts.items()):
        out.write(f"  {key:44s} {n:7d}  {n / seconds:8.1f} msg/s\n")
    if not counts:
        out.write("  nothing\n")
    return 0


async def echo(bus: Bus, name: str, *, count: int | None, full: bool,
               out: IO[str] = sys.stdout) -> int:
    topic, parts = find_topic(name, bus.vehicle)
    seen = 0
    async for key, msg in bus.subscribe(topic, **parts).keyed():
        body = msg.model_dump(mode="json") if full else _short(msg.model_dump())
        out.write(json.dumps({"key": key, "type": topic.type.__name__, "msg": body},
                             default=str) + "\n")
        out.flush()
        seen += 1
        if count is not None and seen >= count:
            return 0
    return 0


async def hz(bus: Bus, name: str, *, seconds: float | None, out: IO[str] = sys.stdout) -> int:
    topic, parts = find_topic(name, bus.vehicle)
    n = 0
    first_t: float | None = None
    last_t: float | None = None

    async def count() -> None:
        nonlocal n, first_t, last_t
        # Every sample, not the newest: a rate counts them all.
        async for msg in bus.subscribe(topic, policy=Policy.LOSSLESS, capacity=16384, **parts):
            n += 1
            t = getattr(msg, "t_s", None)
            if isinstance(t, float):
                first_t = t if first_t is None else first_t
                last_t = t

    async def report() -> None:
        start = time.monotonic()
        while seconds is None or time.monotonic() - start < seconds:
            before = n
            await asyncio.sleep(1.0)
            mission = ""
            if first_t is not None and last_t is not None and last_t > first_t:
                mission = f", {(n - 1) / (last_t - first_t):.2f} per mission s"
            out.write(f"{topic.name}: {n - before} msg/s wall{mission}\n")
            out.flush()

    async with asyncio.TaskGroup() as tg:
        counting = tg.create_task(count())
        await report()
        counting.cancel()
    return 0
