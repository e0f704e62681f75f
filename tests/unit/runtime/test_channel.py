"""The Zenoh-thread to event-loop hand-off, with real threads standing in for Zenoh's."""

from __future__ import annotations

import asyncio
import threading
import time

from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.channel import Channel, ChannelClosed, Counters
from runtime.codec import INVALID, Rejected
from schemas.topics import Policy


def make(policy: Policy, capacity: int, rejects: list | None = None) -> Channel:
    def decode(raw):
        key, value = raw
        if value is None:
            raise Rejected(INVALID, "no value")
        return key, value

    return Channel(
        asyncio.get_running_loop(), policy=policy, capacity=capacity,
        counters=Counters("k", "in"), decode=decode, key_of=lambda raw: raw[0],
        on_reject=lambda raw, exc: rejects.append(raw) if rejects is not None else None,
    )


async def test_latest_keeps_the_newest_and_stays_bounded():
    ch = make(Policy.LATEST, capacity=1)
    n = 20_000

    def produce():
        for i in range(n):
            ch.push(("nav", i))

    producer = threading.Thread(target=produce)
    producer.start()
    got = []
    while True:
        _, v = await ch.get()
        got.append(v)
        assert len(ch) <= 1
        if v == n - 1:
            break
        time.sleep(0.01)  # noqa: ASYNC251 - a slow consumer that blocks the loop
    producer.join()
    assert got == sorted(got) and got[-1] == n - 1
    assert ch.counters.messages + ch.counters.dropped >= n - 1
    assert len(got) < n / 10


async def test_latest_keeps_one_per_key_up_to_capacity():
    ch = make(Policy.LATEST, capacity=3)
    for rnd in range(5):
        for key in ("a", "b", "c"):
            ch.push((key, (key, rnd)))
    await asyncio.sleep(0)
    items = [await ch.get() for _ in range(3)]
    assert sorted(items) == [("a", ("a", 4)), ("b", ("b", 4)), ("c", ("c", 4))]
    ch.push(("d", 1))
    ch.push(("e", 1))
    ch.push(("f", 1))
    ch.push(("g", 1))  # a fourth key evicts the oldest
    await asyncio.sleep(0)
    assert len(ch) == 3 and ch.counters.dropped >= 1


@settings(max_examples=15, deadline=None)
@given(capacity=st.integers(1, 16), n=st.integers(1, 400), bad_every=st.integers(2, 9))
async def test_lossless_delivers_everything_in_order_with_back_pressure(capacity, n, bad_every):
    rejects: list = []
    ch = make(Policy.LOSSLESS, capacity, rejects)
    sent = [("k", None if i % bad_every == 0 else i) for i in range(n)]

    def produce():
        for raw in sent:
            ch.push(raw)

    producer = threading.Thread(target=produce)
    producer.start()
    # Nobody consumes until the producer has either finished or run out of room, so
    # whether it had to wait depends on the counts alone, never on how threads are
    # scheduled. The loop's turns meanwhile drain rejects, which frees room for them.
    for _ in range(1000):
        if ch.waits or not producer.is_alive():
            break
        await asyncio.sleep(0.01)
        assert ch.held <= capacity
    want = [v for _, v in sent if v is not None]
    got = []
    while len(got) < len(want):
        got.append((await asyncio.wait_for(ch.get(), 10))[1])
        assert ch.held <= capacity
    producer.join(5)
    assert not producer.is_alive()
    for _ in range(5):  # trailing rejects are drained on the loop's next turns
        await asyncio.sleep(0)
    assert got == want
    assert len(rejects) == n - len(want) == ch.counters.rejected.get(INVALID, 0)
    if n > capacity + len(rejects) + 1:
        assert ch.waits > 0  # it really had to wait for room


async def test_close_releases_a_blocked_producer_and_the_consumer():
    ch = make(Policy.LOSSLESS, capacity=2)
    done = threading.Event()

    def produce():
        for i in range(10):
            ch.push(("k", i))
        done.set()

    producer = threading.Thread(target=produce)
    producer.start()
    await asyncio.sleep(0.3)
    assert not done.is_set()  # blocked: nobody consumes
    waiter = asyncio.ensure_future(ch.get())
    await asyncio.sleep(0)
    ch.close()
    producer.join(2)
    assert done.is_set()
    assert (await waiter)[1] == 0
    rest = []
    while True:
        try:
            rest.append((await asyncio.wait_for(ch.get(), 1))[1])
        except ChannelClosed:
            break
    assert rest == [1]  # what was already accepted is still delivered; then it ends
