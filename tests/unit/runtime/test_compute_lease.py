"""The compute lease's rules, without a bus: a block holds it from entry to exit however it
ends, blocks nest, holds are on or off; the Context holds it for the queries a service asks
and serves; a service that takes nothing from a mission is given nothing."""

from __future__ import annotations

import asyncio
from types import SimpleNamespace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from runtime.bus import QueryFailed, RefuseQuery
from runtime.clock import WallClock
from runtime.compute import ComputeTracker
from runtime.service import Context, Service
from schemas.compute import ComputeState
from tests.helpers.messages import ADD, Probe


def tracker() -> tuple[ComputeTracker, list[ComputeState]]:
    sent: list[ComputeState] = []
    return ComputeTracker("svc", sent.append), sent


def test_a_block_holds_the_lease_from_its_entry_to_its_exit():
    track, sent = tracker()
    with track("plan"):
        assert track.jobs == 1 and sent[-1].jobs == 1 and sent[-1].what == "plan"
    assert track.jobs == 0 and sent[-1].jobs == 0 and sent[-1].what == ""
    assert len(sent) == 2


def test_a_block_that_raises_releases_the_lease():
    track, sent = tracker()
    with pytest.raises(ValueError), track("plan"):
        raise ValueError("no path")
    assert track.jobs == 0 and sent[-1].jobs == 0


async def test_a_cancelled_block_releases_the_lease():
    track, sent = tracker()
    entered = asyncio.Event()

    async def work() -> None:
        with track("detect"):
            entered.set()
            await asyncio.get_running_loop().create_future()  # until cancelled

    task = asyncio.create_task(work())
    await entered.wait()
    assert track.jobs == 1
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task
    assert track.jobs == 0 and sent[-1].jobs == 0


def test_blocks_nest_and_the_lease_lasts_until_the_last_ends():
    track, sent = tracker()
    with track("serve:plan"):
        with track("worker:solve"):
            assert sent[-1].jobs == 2 and sent[-1].what == "serve:plan,worker:solve"
        assert sent[-1].jobs == 1 and sent[-1].what == "serve:plan"
    assert [s.jobs for s in sent] == [1, 2, 1, 0]


def test_a_hold_is_on_or_off_and_apart_from_blocks_of_its_name():
    track, sent = tracker()
    track.hold("mission", True)
    track.hold("mission", True)  # not counted twice, not said twice
    assert [s.jobs for s in sent] == [1]
    with track("mission"):
        assert track.jobs == 2
        track.hold("mission", False)  # ends the hold, not the block
        assert track.jobs == 1 and sent[-1].what == "mission"
    assert track.jobs == 0
    track.hold("mission", False)
    assert [s.jobs for s in sent] == [1, 2, 1, 0]


# An operation on the tracker: open a block, close the newest open one, or set a hold.
ops = st.lists(st.one_of(st.tuples(st.just("open"), st.sampled_from("abc")),
                         st.tuples(st.just("close"), st.none()),
                         st.tuples(st.sampled_from(["on", "off"]), st.sampled_from("ab"))),
               max_size=30)


@given(ops)
def test_the_lease_is_held_exactly_while_a_block_or_a_hold_is_open(steps):
    track, sent = tracker()
    open_blocks: list = []
    holds: set[str] = set()
    for op, what in steps:
        if op == "open":
            block = track(what)
            block.__enter__()
            open_blocks.append((what, block))
        elif op == "close" and open_blocks:
            open_blocks.pop()[1].__exit__(None, None, None)
        elif op in ("on", "off"):
            holds.add(what) if op == "on" else holds.discard(what)
            track.hold(what, op == "on")
        assert track.jobs == len(open_blocks) + len(holds)
        if sent:  # what was said last is what is so
            assert sent[-1].jobs == track.jobs
            assert set(filter(None, sent[-1].what.split(","))) == (
                {w for w, _ in open_blocks} | holds)
    while open_blocks:
        open_blocks.pop()[1].__exit__(None, None, None)
    for what in list(holds):
        track.hold(what, False)
    assert track.jobs == 0 and (not sent or sent[-1].jobs == 0)


# -- the Context's defaults, on a bus of the test's own ---------------------------------------

class FakeQueryable:
    """Serves the given requests one by one, keeping what the handler returned or raised."""

    def __init__(self, topic, requests: list[Probe]) -> None:
        self.topic = topic
        self.requests = requests
        self.answers: list[object] = []

    async def serve(self, handler, *, concurrency: int = 4) -> None:
        for req in self.requests:
            try:
                self.answers.append(await handler(req))
            except Exception as exc:
                self.answers.append(exc)


class FakeBus:
    vehicle = "auv1"

    def __init__(self) -> None:
        self.states: list[ComputeState] = []
        self.reply: asyncio.Future = asyncio.get_running_loop().create_future()
        self.served: FakeQueryable | None = None
        self.requests: list[Probe] = []

    def publisher(self, topic, **parts):
        return SimpleNamespace(put=self.states.append)

    async def query(self, topic, request, *, timeout_s: float, **parts):
        return await self.reply

    def queryable(self, topic, **parts):
        self.served = FakeQueryable(topic, self.requests)
        return self.served


class Adder(Service):
    name = "adder"
    reads = (ADD,)
    writes = (ADD,)


def context(bus: FakeBus) -> Context:
    return Context(name="adder", service=Adder, bus=bus, clock=WallClock(), log=None)


async def test_an_asked_query_holds_the_lease_until_its_reply():
    bus = FakeBus()
    ctx = context(bus)
    asking = asyncio.create_task(ctx.query(ADD, Probe(seq=1), timeout_s=5.0))
    await asyncio.sleep(0)
    assert ctx.computing.jobs == 1 and bus.states[-1].what == "ask:test_add"
    bus.reply.set_result(Probe(seq=2))
    assert (await asking).seq == 2
    assert ctx.computing.jobs == 0 and bus.states[-1].jobs == 0


@pytest.mark.parametrize("ending", ["failed", "cancelled"])
async def test_an_asked_query_that_fails_or_is_cancelled_releases_the_lease(ending):
    bus = FakeBus()
    ctx = context(bus)
    asking = asyncio.create_task(ctx.query(ADD, Probe(seq=1), timeout_s=5.0))
    await asyncio.sleep(0)
    assert ctx.computing.jobs == 1
    if ending == "failed":
        bus.reply.set_exception(QueryFailed("timeout", "nobody answered"))
        with pytest.raises(QueryFailed):
            await asking
    else:
        asking.cancel()
        with pytest.raises(asyncio.CancelledError):
            await asking
    assert ctx.computing.jobs == 0 and bus.states[-1].jobs == 0


async def test_a_served_query_holds_the_lease_while_its_handler_runs_and_not_after():
    bus = FakeBus()
    bus.requests = [Probe(seq=1), Probe(seq=-1)]
    ctx = context(bus)
    seen: list[tuple[int, str]] = []

    async def handler(req: Probe) -> Probe:
        seen.append((ctx.computing.jobs, bus.states[-1].what))
        if req.seq < 0:
            raise RefuseQuery("negative", "no")
        return Probe(seq=req.seq + 1)

    await ctx.queryable(ADD).serve(handler)
    assert seen == [(1, "serve:test_add")] * 2
    assert bus.served is not None
    assert bus.served.answers[0] == Probe(seq=2)
    assert isinstance(bus.served.answers[1], RefuseQuery)  # a refusal still ends the hold
    assert ctx.computing.jobs == 0 and [s.jobs for s in bus.states] == [1, 0, 1, 0]


def test_a_service_takes_nothing_from_a_mission_unless_it_says_so():
    assert Service.mission_params(object()) == {}
    assert Adder.mission_params(None) == {}
