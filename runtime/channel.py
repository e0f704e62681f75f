"""The hand-off from Zenoh's threads to one asyncio event loop, bounded by a delivery policy.

A Zenoh callback only appends the raw sample to an inbox and, when the loop is not already
draining, schedules one drain; the loop keeps draining while samples keep coming, so a
stream costs one wake-up per quiet gap rather than one per sample, and nothing piles up in
the loop's own queue however slow the consumer is. The drain decodes, validates and counts
every sample, then queues the good ones:

- LATEST keeps the newest sample per key (at most `capacity` keys): older ones are dropped
  and counted; memory is bounded whatever the rates.
- LOSSLESS keeps every sample in order; when `capacity` samples are held, the Zenoh thread
  waits for room, which pushes back on the network instead of losing data.
"""

from __future__ import annotations

import asyncio
import itertools
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from runtime.codec import Rejected
from schemas.topic import Policy

Raw = TypeVar("Raw")
Item = TypeVar("Item")

# Samples decoded per drain before the loop gets a turn for other tasks.
DRAIN_BATCH = 256


class ChannelClosed(Exception):
    pass


@dataclass
class Counters:
    """What one subscription, publisher or queryable has seen; read by health records."""

    key: str
    direction: str
    messages: int = 0
    dropped: int = 0
    rejected: dict[str, int] = field(default_factory=dict)

    def reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())


class Channel(Generic[Raw, Item]):
    """A bounded inbox filled from any thread and drained by one event loop.

    `decode(raw)` turns a raw sample into an item or raises Rejected; `key_of(raw)` names
    the sample's key for the LATEST policy; `on_reject(raw, rejected)` runs on the loop for
    each refused sample (to log it, or to answer a query with an error); `on_discard(raw)`
    for each sample still unread at close.

    The producer's fast path takes no lock: it relies on deque and dict operations and
    `next()` on an itertools counter being atomic under the GIL, so that a Zenoh thread never
    waits on the loop for anything but room in a full LOSSLESS channel.
    """

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        *,
        policy: Policy,
        capacity: int,
        counters: Counters,
        decode: Callable[[Raw], Item],
        key_of: Callable[[Raw], str],
        on_reject: Callable[[Raw, Rejected], None],
        on_discard: Callable[[Raw], None] | None = None,
    ) -> None:
        if capacity < 1:
            raise ValueError("capacity must be at least 1")
        self._loop = loop
        self._latest = policy is Policy.LATEST
        self._capacity = capacity
        self.counters = counters
        self._decode = decode
        self._key_of = key_of
        self._on_reject = on_reject
        self._on_discard = on_discard
        self._inbox_deque: deque[Raw] = deque()  # LOSSLESS
        self._inbox_latest: dict[str, Raw] = {}  # LATEST, by key
        self._ready_deque: deque[Item] = deque()
        self._ready_latest: dict[str, Item] = {}
        # LOSSLESS room: samples held = pushed - released.
        self._pushed = itertools.count()
        self._released = 0  # written by the loop only
        self._low_water = capacity // 2
        self._room = threading.Condition()
        self._producer_waiting = False
        self._inbox_drops = 0  # LATEST: superseded before the loop saw them
        self._ready_drops = 0  # LATEST: superseded before the consumer took them
        self._wake_pending = False
        self._closed = False
        self._event = asyncio.Event()
        self.waits = 0  # LOSSLESS: times a Zenoh thread had to wait for room

    # -- any thread (Zenoh's) -------------------------------------------------------------

    def push(self, raw: Raw) -> None:
        if self._closed:
            return
        if self._latest:
            inbox = self._inbox_latest
            key = self._key_of(raw)
            if key in inbox:
                self._inbox_drops += 1
            elif len(inbox) >= self._capacity:
                try:
                    inbox.pop(next(iter(inbox)))
                    self._inbox_drops += 1
                except (KeyError, StopIteration, RuntimeError):
                    pass  # the loop emptied it meanwhile
            inbox[key] = raw
        else:
            held = next(self._pushed) - self._released
            if held >= self._capacity:
                self._wait_for_room(held)
                if self._closed:
                    return
            self._inbox_deque.append(raw)
        # Wake the loop once per burst. The loop clears the flag before it drains, so a
        # sample appended after its last look always schedules a new drain.
        if not self._wake_pending:
            self._wake_pending = True
            try:
                self._loop.call_soon_threadsafe(self._drain)
            except RuntimeError:
                pass  # the loop is closed: the process is ending

    def _wait_for_room(self, held: int) -> None:
        self.waits += 1
        pushed = held + self._released  # this sample's number
        with self._room:
            self._producer_waiting = True
            while pushed - self._released >= self._capacity and not self._closed:
                self._room.wait(0.05)

    # -- the loop's thread -----------------------------------------------------------------

    def _take(self) -> list[Raw]:
        batch: list[Raw] = []
        if self._latest:
            inbox = self._inbox_latest
            while inbox:
                try:
                    batch.append(inbox.popitem()[1])
                except KeyError:
                    break
        else:
            inbox_q = self._inbox_deque
            while inbox_q and len(batch) < DRAIN_BATCH:
                batch.append(inbox_q.popleft())
        return batch

    def _drain(self) -> None:
        batch = self._take()
        if not batch:
            # Quiet: the next sample wakes the loop again. Clear the flag first, then look
            # once more, so a sample that slipped in between is not stranded.
            self._wake_pending = False
            if self._inbox_deque or self._inbox_latest:
                self._wake_pending = True
                self._loop.call_soon(self._drain)
            return
        refused = 0
        for raw in batch:
            try:
                item = self._decode(raw)
            except Rejected as exc:
                self.counters.reject(exc.reason)
                refused += 1
                self._on_reject(raw, exc)
                continue
            self.counters.messages += 1
            if self._latest:
                ready = self._ready_latest
                key = self._key_of(raw)
                if ready.pop(key, None) is not None:
                    self._ready_drops += 1
                elif len(ready) >= self._capacity:
                    del ready[next(iter(ready))]
                    self._ready_drops += 1
                ready[key] = item
            else:
                self._ready_deque.append(item)
        if self._latest:
            self.counters.dropped = self._inbox_drops + self._ready_drops
        elif refused:
            self._release(refused)
        if self._ready_latest or self._ready_deque:
            self._event.set()
        # Look again after the consumer has had its turn: while samples keep coming they are
        # picked up here, without a wake-up from Zenoh's thread for each one.
        self._loop.call_soon(self._drain)

    def _release(self, n: int) -> None:
        self._released += n
        # Wake a waiting Zenoh thread only once half the room is free: one wake-up (and
        # one GIL hand-over) per many samples, not one per sample.
        if self._producer_waiting and self.held <= self._low_water:
            with self._room:
                self._producer_waiting = False
                self._room.notify_all()

    def get_nowait(self) -> Item:
        """The next item; raises IndexError when there is none yet."""
        if self._latest:
            ready = self._ready_latest
            if not ready:
                raise IndexError("empty")
            return ready.pop(next(iter(ready)))
        item = self._ready_deque.popleft()
        self._release(1)
        return item

    async def get(self) -> Item:
        """The next item, waiting for one; raises ChannelClosed once closed and empty."""
        while True:
            if self._ready_latest or self._ready_deque:
                return self.get_nowait()
            if self._closed:
                raise ChannelClosed
            self._event.clear()
            await self._event.wait()

    def __len__(self) -> int:
        return len(self._ready_latest) + len(self._ready_deque)

    @property
    def held(self) -> int:
        """Samples taken in and not yet handed to the consumer."""
        return (len(self._inbox_deque) + len(self._ready_deque) + len(self._inbox_latest)
                + len(self._ready_latest))

    def close(self) -> None:
        """Stop accepting samples and wake everyone waiting, on either side. Loop thread."""
        self._closed = True
        with self._room:
            self._room.notify_all()
        leftovers = list(self._inbox_latest.values()) + list(self._inbox_deque)
        self._inbox_latest.clear()
        self._inbox_deque.clear()
        if self._on_discard is not None:
            for raw in leftovers:
                self._on_discard(raw)
        self._event.set()

    @property
    def closed(self) -> bool:
        return self._closed
