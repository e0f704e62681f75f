"""Small services the integration tests run as real processes, through `auv service`."""

from __future__ import annotations

import asyncio
import os
import time

from pydantic import Field

from runtime.bus import RefuseQuery
from runtime.clock import MasterClock
from runtime.service import Service
from runtime.tasks import run_with_daemons, until_cancelled
from schemas.base import Model
from schemas.topics import CLOCK
from tests.helpers.messages import ADD, ECHO_IN, ECHO_OUT, FLOOD, REPORT, RETAINED, STATE, Probe


def rss_kb() -> int:
    with open(f"/proc/{os.getpid()}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


class Echo(Service):
    """Republishes every message of every schema from echo/in/<Type> to echo/out/<Type>."""

    name = "echo"
    reads = tuple(ECHO_IN.values())
    writes = tuple(ECHO_OUT.values())

    async def run(self) -> None:
        relays = [self.ctx.subscribe(ECHO_IN[name]).feed(self.ctx.publisher(ECHO_OUT[name]).put)
                  for name in ECHO_IN]
        self.ctx.ready()
        await run_with_daemons(until_cancelled(), *relays)


class ClockParams(Model):
    speed: float = Field(50.0, gt=0)
    rate_hz: float = Field(20.0, gt=0, description="ticks per wall second")


class ClockMaster(Service):
    """Owns and publishes a mission clock, as the simulated frontseat will."""

    name = "clockmaster"
    Params = ClockParams
    writes = (CLOCK,)

    async def run(self) -> None:
        master = MasterClock(self.params.speed)
        pub = self.ctx.publisher(CLOCK)
        self.ctx.ready()
        while True:
            pub.put(master.tick())
            await asyncio.sleep(1.0 / self.params.rate_hz)


class TickerParams(Model):
    period_s: float = Field(1.0, gt=0, description="mission seconds")


class Ticker(Service):
    """A periodic timer in mission time; reports when each tick really fired."""

    name = "ticker"
    Params = TickerParams
    writes = (REPORT,)

    async def run(self) -> None:
        pub = self.ctx.publisher(REPORT, service=self.ctx.name)
        self.ctx.ready()
        seq = 0
        async for _due in self.ctx.clock.every(self.params.period_s):
            pub.put(Probe(seq=seq, t_s=self.ctx.clock.now(), wall=time.time()))
            seq += 1


class SlowParams(Model):
    work_s: float = Field(0.2, gt=0, description="wall seconds of blocking work per message")


class SlowConsumer(Service):
    """Reads a latest-only stream and blocks its whole event loop on every message."""

    name = "slow"
    Params = SlowParams
    reads = (STATE,)
    writes = (REPORT,)

    async def run(self) -> None:
        pub = self.ctx.publisher(REPORT, service=self.ctx.name)
        states = self.ctx.subscribe(STATE)
        self.ctx.ready()
        # After the subscription, on the same session: whoever hears this already reaches it.
        pub.put(Probe(seq=-1, rss_kb=rss_kb(), note="ready"))
        async for msg in states:
            time.sleep(self.params.work_s)  # noqa: ASYNC251 - hogs the loop, on purpose
            pub.put(Probe(seq=int(msg.t_s), wall=time.time(), rss_kb=rss_kb()))


class Adder(Service):
    """A queryable: replies seq + 1, refuses negative numbers, takes `delay_s` per query."""

    name = "adder"
    writes = (ADD, RETAINED)

    async def run(self) -> None:
        self.ctx.publisher(RETAINED).put(Probe(seq=42, note="published once, at start"))

        async def add(req: Probe) -> Probe:
            if req.seq < 0:
                raise RefuseQuery("negative", f"seq {req.seq} < 0")
            if req.values:
                await asyncio.sleep(req.values[0])  # the client asks for a slow answer
            return Probe(seq=req.seq + 1, wall=time.time())

        queries = self.ctx.queryable(ADD)
        self.ctx.ready()
        await queries.serve(add, concurrency=8)


class Crasher(Service):
    """Fails after a moment, to exercise restart policies."""

    name = "crasher"
    writes = (REPORT,)

    async def run(self) -> None:
        self.ctx.ready()
        await asyncio.sleep(0.5)
        raise RuntimeError("crashing on purpose")


class Flooder(Service):
    """Publishes a lossless stream as fast as the network takes it."""

    name = "flooder"
    writes = (FLOOD,)

    async def run(self) -> None:
        pub = self.ctx.publisher(FLOOD)
        self.ctx.ready()
        seq = 0
        while True:
            pub.put(Probe(seq=seq))
            seq += 1
            if seq % 100 == 0:
                await asyncio.sleep(0)


class SelfListenerParams(Model):
    capacity: int = Field(4, gt=0)
    puts: int = Field(2000, gt=0)


class SelfListener(Service):
    """Listens to every key with little room and does not read, as a recorder that fell
    behind, while it publishes reports of its own; then reads until it hears another
    session's STATE, and reports how many of its own samples it was given."""

    name = "selflistener"
    Params = SelfListenerParams
    reads = (STATE,)
    writes = (REPORT,)

    async def run(self) -> None:
        raw = self.ctx.bus.subscribe_raw(capacity=self.params.capacity)
        pub = self.ctx.publisher(REPORT, service=self.ctx.name)
        self.ctx.ready()
        for seq in range(self.params.puts):
            pub.put(Probe(seq=seq))
            if seq % 100 == 0:
                await asyncio.sleep(0)
        own, state = 0, STATE.key(self.ctx.vehicle)
        async for sample in raw:
            own += sample.key == pub.key
            if sample.key == state:
                break
        pub.put(Probe(seq=self.params.puts, note=f"own {own}"))
        await until_cancelled()


def hang_in_a_call() -> None:
    """Stand for a call that never returns (a blocked write, a lock that is never freed)."""
    while True:
        time.sleep(3600)


def block_the_loop(wall_s: float) -> None:
    """Stand for a call that blocks for a while and then returns (a slow disk, a full pipe)."""
    time.sleep(wall_s)


class StallParams(Model):
    stall_s: float = Field(7.0, gt=0)


class Stall(Service):
    """Gets ready, then blocks its event loop once for `stall_s` wall seconds, and runs on."""

    name = "stall"
    Params = StallParams

    async def run(self) -> None:
        self.ctx.ready()
        await asyncio.sleep(0.5)
        block_the_loop(self.params.stall_s)
        await until_cancelled()


class Stuck(Service):
    """Gets ready, then blocks its event loop in a call: Ctrl-C never gets through."""

    name = "stuck"

    async def run(self) -> None:
        self.ctx.ready()
        await asyncio.sleep(0.2)
        hang_in_a_call()
