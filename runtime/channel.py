"""The hand-off from Zenoh's threads to one asyncio event loop, bounded by a delivery policy.

A Zenoh callback only appends the raw sample to an inbox and, when no wake-up is already
pending, schedules one drain on the loop; so a burst costs one `call_soon_threadsafe`, and
nothing piles up in the loop's own queue however slow the consumer is. The drain decodes,
validates and counts every sample, then queues the good ones:

- LATEST keeps the newest sample per key (at most `capacity` keys): older ones are dropped
  and counted; memory is bounded whatever the rates.
- LOSSLESS keeps every sample in order; when `capacity` samples are held, the Zenoh thread
  waits for room, which pushes back on the network instead of losing data.
"""

from __future__ import annotations

import asyncio
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from runtime.codec import Rejected
from schemas.topics import Policy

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
    each refused sample (to log it, or to answer a query with an error).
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
        self._lock = threading.Lock()
        self._room = threading.Condition(self._lock)
        self._inbox: deque[Raw] | dict[str, Raw] = {} if self._latest else deque()
        self._ready: deque[Item] | dict[str, Item] = {} if self._latest else deque()
        self._held = 0  # LOSSLESS: samples in the inbox and ready together
        self._wake_pending = False
        self._closed = False
        self._event = asyncio.Event()
        self.waits = 0  # LOSSLESS: times a Zenoh thread had to wait for room

    # -- any thread (Zenoh's) -------------------------------------------------------------

    def push(self, raw: Raw) -> None:
        with self._lock:
            if self._closed:
                return
            if self._latest:
                key = self._key_of(raw)
                inbox = self._inbox
                assert isinstance(inbox, dict)
                if inbox.pop(key, None) is not None:
                    self.counters.dropped += 1
                elif len(inbox) >= self._capacity:
                    del inbox[next(iter(inbox))]
                    self.counters.dropped += 1
                inbox[key] = raw
            else:
                if self._held >= self._capacity:
                    self.waits += 1
                    while self._held >= self._capacity and not self._closed:
                        self._room.wait(0.5)
                    if self._closed:
                        return
                self._held += 1
                self._inbox.append(raw)  # type: ignore[union-attr]
            if self._wake_pending:
                return
            self._wake_pending = True
        try:
            self._loop.call_soon_threadsafe(self._drain)
        except RuntimeError:
            pass  # the loop is closed: the process is ending

    # -- the loop's thread -----------------------------------------------------------------

    def _take(self) -> list[Raw]:
        with self._lock:
            inbox = self._inbox
            if self._latest:
                assert isinstance(inbox, dict)
                batch = list(inbox.values())
                inbox.clear()
            else:
                assert isinstance(inbox, deque)
                n = min(len(inbox), DRAIN_BATCH)
                batch = [inbox.popleft() for _ in range(n)]
            more = bool(inbox)
            if not more:
                self._wake_pending = False
        if more:
            self._loop.call_soon(self._drain)
        return batch

    def _drain(self) -> None:
        refused = 0
        for raw in self._take():
            try:
                item = self._decode(raw)
            except Rejected as exc:
                self.counters.reject(exc.reason)
                refused += 1
                self._on_reject(raw, exc)
                continue
            self.counters.messages += 1
            if self._latest:
                ready = self._ready
                assert isinstance(ready, dict)
                key = self._key_of(raw)
                if ready.pop(key, None) is not None:
                    self.counters.dropped += 1
                elif len(ready) >= self._capacity:
                    del ready[next(iter(ready))]
                    self.counters.dropped += 1
                ready[key] = item
            else:
                self._ready.append(item)  # type: ignore[union-attr]
        if refused and not self._latest:
            self._release(refused)
        if self._ready:
            self._event.set()

    def _release(self, n: int) -> None:
        with self._lock:
            self._held -= n
            self._room.notify(n)

    def get_nowait(self) -> Item:
        """The next item; raises IndexError when there is none yet."""
        ready = self._ready
        if self._latest:
            assert isinstance(ready, dict)
            if not ready:
                raise IndexError("empty")
            return ready.pop(next(iter(ready)))
        assert isinstance(ready, deque)
        item = ready.popleft()
        self._release(1)
        return item

    async def get(self) -> Item:
        """The next item, waiting for one; raises ChannelClosed once closed and empty."""
        while True:
            if self._ready:
                return self.get_nowait()
            if self._closed:
                raise ChannelClosed
            self._event.clear()
            await self._event.wait()

    def __len__(self) -> int:
        return len(self._ready)

    def close(self) -> None:
        """Stop accepting samples and wake everyone waiting, on either side. Loop thread."""
        with self._lock:
            self._closed = True
            leftovers = list(self._inbox.values() if self._latest else self._inbox)  # type: ignore[union-attr]
            self._inbox.clear()
            self._room.notify_all()
        if self._on_discard is not None:
            for raw in leftovers:
                self._on_discard(raw)
        self._event.set()

    @property
    def closed(self) -> bool:
        return self._closed
