"""The typed bus: one Zenoh session, publishers, subscriptions, queries and presence.

Everything a service says or hears goes through here, typed by the table in
`schemas.topics`. Zenoh callbacks only push into a `Channel`; decoding, validation and
counting happen on the event loop. Multicast scouting is always off: endpoints are explicit.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Generic, Literal, TypeVar

import structlog
import zenoh
from zenoh import ext as zext

from runtime.channel import Channel, ChannelClosed, Counters
from runtime.codec import NOT_A_PUT, Rejected, decode, encode, encoding_of
from runtime.log import RateLimitedLog
from schemas.base import Message
from schemas.health import TopicCounters
from schemas.query import QueryError
from schemas.system import PRESENCE
from schemas.topic import Policy, QueryTopic, Topic

M = TypeVar("M", bound=Message)
T = TypeVar("T")
Req = TypeVar("Req", bound=Message)
Rep = TypeVar("Rep", bound=Message)

# How a Zenoh session joins (not the frontseat's mode, schemas.frontseat.Mode).
SessionMode = Literal["client", "peer", "router"]


@dataclass(frozen=True)
class BusConfig:
    """How to join Zenoh: the mode and explicit endpoints (no multicast scouting)."""

    mode: SessionMode = "client"
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    connect_timeout_s: float = 10.0
    # More Zenoh configuration, laid over the above: authentication, access control, TLS.
    extra: dict[str, Any] = field(default_factory=dict)

    def to_zenoh(self) -> zenoh.Config:
        conf: dict[str, Any] = {
            "mode": self.mode,
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
            # Timestamps let publishers of retained topics keep a cache for late joiners.
            "timestamping": {"enabled": {"router": True, "peer": True, "client": True}},
        }
        if self.connect:
            conf["connect"] = {
                "endpoints": list(self.connect),
                "timeout_ms": int(self.connect_timeout_s * 1000),
                "exit_on_failure": True,
            }
        if self.listen:
            conf["listen"] = {"endpoints": list(self.listen)}
        return zenoh.Config.from_json5(json.dumps(_merge(conf, self.extra)))


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """`extra` laid over `base`, section by section."""
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


class BusError(Exception):
    pass


class QueryFailed(Exception):
    """The queryable answered with an error, or nobody answered."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


class Publisher(Generic[M]):
    """Publishes one topic on one key; checks the type of what it is given."""

    def __init__(self, bus: Bus, topic: Topic[M], key: str, block: bool = False) -> None:
        self.topic = topic
        self.key = key
        self.counters = bus._counters(key, "out")
        lossless = block or topic.policy is Policy.LOSSLESS
        qos: dict[str, Any] = {
            "encoding": encoding_of(topic.type),
            "congestion_control": (
                zenoh.CongestionControl.BLOCK if lossless else zenoh.CongestionControl.DROP
            ),
            "express": not lossless,
        }
        if topic.retained:
            self._pub = zext.declare_advanced_publisher(
                bus.session,
                key,
                cache=zext.CacheConfig(topic.retained),
                publisher_detection=True,
                **qos,
            )
        else:
            self._pub = bus.session.declare_publisher(key, **qos)

    def put(self, msg: M) -> None:
        if type(msg) is not self.topic.type:
            raise TypeError(
                f"{self.key} carries {self.topic.type.__name__}, not {type(msg).__name__}"
            )
        self._pub.put(encode(msg))
        self.counters.messages += 1

    def put_encoded(self, payload: bytes) -> None:
        """Send bytes that are already this topic's payload, unchecked: a replay sends what
        was recorded, exactly."""
        self._pub.put(payload)
        self.counters.messages += 1


class _Stream(Generic[T]):
    """What every subscription shares: a channel drained by `async for`, and closing it."""

    _channel: Channel[Any, T]

    async def _items(self) -> AsyncIterator[T]:
        try:
            while True:
                yield await self._channel.get()
        except ChannelClosed:
            return

    def close(self) -> None:
        self._channel.close()


class Subscription(_Stream[tuple[str, M]], Generic[M]):
    """An `async for` stream of validated messages on a topic (or all its instances)."""

    def __init__(self, bus: Bus, topic: Topic[M], key: str, *, policy: Policy | None = None,
                 capacity: int | None = None) -> None:
        self.topic = topic
        self.key = key
        self._log = bus.rejections
        wildcard = "*" in key
        self._channel: Channel[zenoh.Sample, tuple[str, M]] = Channel(
            bus.loop,
            policy=policy or topic.policy,
            capacity=capacity or topic.capacity,
            counters=bus._counters(key, "in"),
            decode=self._decode,
            # Only wildcard subscriptions pay for the sample's own key.
            key_of=(lambda s: str(s.key_expr)) if wildcard else (lambda s: key),
            on_reject=self._rejected,
        )
        # The callback runs on Zenoh's thread and only appends the sample to the channel.
        handler = zenoh.handlers.Callback(self._channel.push, indirect=True)
        if topic.retained:
            self._sub = zext.declare_advanced_subscriber(
                bus.session,
                key,
                handler,
                history=zext.HistoryConfig(detect_late_publishers=True, max_samples=topic.retained),
            )
        else:
            self._sub = bus.session.declare_subscriber(key, handler)
        bus._closeables.append(self)

    def _decode(self, sample: zenoh.Sample) -> tuple[str, M]:
        key = str(sample.key_expr) if "*" in self.key else self.key
        if sample.kind != zenoh.SampleKind.PUT:
            raise Rejected(NOT_A_PUT, "a delete, not a message")
        return key, decode(self.topic.type, sample.payload.to_bytes(), str(sample.encoding))

    def _rejected(self, sample: zenoh.Sample, exc: Rejected) -> None:
        self._log.warning("message_rejected", key=str(sample.key_expr), reason=exc.reason,
                          detail=exc.detail)

    @property
    def counters(self) -> Counters:
        return self._channel.counters

    def __aiter__(self) -> AsyncIterator[M]:
        return self._messages()

    async def _messages(self) -> AsyncIterator[M]:
        try:
            while True:
                yield (await self._channel.get())[1]
        except ChannelClosed:
            return

    def keyed(self) -> AsyncIterator[tuple[str, M]]:
        """Like iterating, but with the concrete key of each message (for wildcards)."""
        return self._items()

    async def next(self, timeout_s: float | None = None) -> M:
        """The next message; asyncio.TimeoutError after timeout_s wall seconds."""
        return (await asyncio.wait_for(self._channel.get(), timeout_s))[1]

    async def feed(self, handle: Callable[[M], object]) -> None:
        """Hand every message to `handle`, until the subscription closes: the daemon that
        feeds a service's state or its pure core."""
        async for msg in self:
            handle(msg)

    def take_nowait(self) -> M:
        """The next message already here; IndexError when there is none."""
        return self._channel.get_nowait()[1]


@dataclass(frozen=True, slots=True)
class RawSample:
    key: str
    payload: bytes
    encoding: str


class RawSubscription(_Stream[RawSample]):
    """Every sample under a key expression as it came, undecoded: for recorders and tools
    that must keep what was said, good or bad. Lossless, and only other sessions' samples:
    this session's own are delivered inside its put, on the loop's thread, so once a
    subscriber that fell behind has Zenoh's thread waiting for room, a put of its own would
    wait for the loop, which alone makes room."""

    def __init__(self, bus: Bus, key_expr: str, capacity: int) -> None:
        self.key = key_expr

        def raw(sample: zenoh.Sample) -> RawSample:
            if sample.kind != zenoh.SampleKind.PUT:
                raise Rejected(NOT_A_PUT, "a delete, not a message")
            return RawSample(str(sample.key_expr), sample.payload.to_bytes(),
                             str(sample.encoding))

        self._channel: Channel[zenoh.Sample, RawSample] = Channel(
            bus.loop, policy=Policy.LOSSLESS, capacity=capacity,
            counters=bus._counters(key_expr, "in"), decode=raw, key_of=lambda s: key_expr,
            on_reject=lambda s, e: None)
        self._sub = bus.session.declare_subscriber(
            key_expr, zenoh.handlers.Callback(self._channel.push, indirect=True),
            allowed_origin=zenoh.Locality.REMOTE)
        bus._closeables.append(self)

    def __aiter__(self) -> AsyncIterator[RawSample]:
        return self._items()


class Request(Generic[Req, Rep]):
    """One query being served: the validated request and a way to answer it once."""

    def __init__(self, query: zenoh.Query, message: Req, reply_type: type[Rep]) -> None:
        self._query = query
        self.message = message
        self._reply_type = reply_type
        self.answered = False

    def reply(self, msg: Rep) -> None:
        if type(msg) is not self._reply_type:
            raise TypeError(f"reply must be {self._reply_type.__name__}")
        self._finish(lambda q: q.reply(q.key_expr, encode(msg), encoding=encoding_of(type(msg))))

    def fail(self, reason: str, detail: str = "") -> None:
        err = QueryError(reason=reason[:64], detail=detail[:2000])
        self._finish(lambda q: q.reply_err(encode(err), encoding=encoding_of(QueryError)))

    def _finish(self, send: Callable[[zenoh.Query], None]) -> None:
        if self.answered:
            return
        self.answered = True
        try:
            send(self._query)
        finally:
            self._query.drop()  # finalises the query, so the querier does not wait on


def _fail_raw(query: zenoh.Query, reason: str, detail: str) -> None:
    try:
        query.reply_err(encode(QueryError(reason=reason, detail=detail[:2000])),
                        encoding=encoding_of(QueryError))
    finally:
        query.drop()


class RefuseQuery(Exception):
    """Raise from a query handler to answer with this reason and detail."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


class Queryable(Generic[Req, Rep]):
    """Queries on one key, validated; invalid ones are answered with an error and counted."""

    def __init__(self, bus: Bus, topic: QueryTopic[Req, Rep], key: str) -> None:
        self.topic = topic
        self.key = key
        self._log = bus.rejections
        self._channel: Channel[zenoh.Query, Request[Req, Rep]] = Channel(
            bus.loop,
            policy=Policy.LOSSLESS,
            capacity=topic.capacity,
            counters=bus._counters(key, "serve"),
            decode=self._decode,
            key_of=lambda q: key,
            on_reject=self._rejected,
            on_discard=lambda q: _fail_raw(q, "shutting_down", "the service is stopping"),
        )
        self._q = bus.session.declare_queryable(
            key, zenoh.handlers.Callback(self._channel.push, indirect=True), complete=True
        )
        bus._closeables.append(self)

    def _decode(self, query: zenoh.Query) -> Request[Req, Rep]:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        enc = str(query.encoding) if query.encoding is not None else None
        return Request(query, decode(self.topic.request, payload, enc), self.topic.reply)

    def _rejected(self, query: zenoh.Query, exc: Rejected) -> None:
        self._log.warning("query_rejected", key=self.key, reason=exc.reason, detail=exc.detail)
        _fail_raw(query, "invalid_request", f"{exc.reason}: {exc.detail}")

    async def serve(
        self, handler: Callable[[Req], Awaitable[Rep]], *, concurrency: int = 4
    ) -> None:
        """Answer queries until cancelled, up to `concurrency` at once.

        A handler's reply is sent as is; RefuseQuery becomes an error reply with its reason;
        any other exception becomes `internal` and is logged, and serving goes on.
        """
        slots = asyncio.Semaphore(concurrency)

        async def one(req: Request[Req, Rep]) -> None:
            try:
                req.reply(await handler(req.message))
            except RefuseQuery as exc:
                req.fail(exc.reason, exc.detail)
            except asyncio.CancelledError:
                req.fail("shutting_down", "the service is stopping")
                raise
            except Exception as exc:
                self._log.error("query_handler_failed", key=self.key, error=repr(exc))
                req.fail("internal", repr(exc))
            finally:
                slots.release()

        async with asyncio.TaskGroup() as tg:
            while True:
                await slots.acquire()
                try:
                    req = await self._channel.get()
                except ChannelClosed:
                    slots.release()
                    return
                tg.create_task(one(req))

    def close(self) -> None:
        self._channel.close()
        while True:
            try:
                req = self._channel.get_nowait()
            except IndexError:
                break
            req.fail("shutting_down", "the service is stopping")


@dataclass(frozen=True, slots=True)
class PresenceChange:
    service: str
    key: str
    alive: bool


class PresenceWatch(_Stream[PresenceChange]):
    """`async for` over services appearing and disappearing (liveliness tokens)."""

    def __init__(self, bus: Bus, vehicle: str) -> None:
        pattern = PRESENCE.format(vehicle=vehicle, service="*")
        prefix = pattern[:-1]
        self._channel: Channel[zenoh.Sample, PresenceChange] = Channel(
            bus.loop,
            policy=Policy.LOSSLESS,
            capacity=1024,
            counters=bus._counters(pattern, "in"),
            decode=lambda s: PresenceChange(
                str(s.key_expr).removeprefix(prefix), str(s.key_expr),
                s.kind == zenoh.SampleKind.PUT,
            ),
            key_of=lambda s: str(s.key_expr),
            on_reject=lambda s, e: None,
        )
        self._sub = bus.session.liveliness().declare_subscriber(
            pattern, zenoh.handlers.Callback(self._channel.push, indirect=True), history=True
        )
        bus._closeables.append(self)

    def __aiter__(self) -> AsyncIterator[PresenceChange]:
        return self._items()


class Bus:
    """One Zenoh session, typed. Create with `await Bus.open(config, vehicle)`."""

    def __init__(self, session: zenoh.Session, vehicle: str, loop: asyncio.AbstractEventLoop):
        self.session = session
        self.vehicle = vehicle
        self.loop = loop
        self.log = structlog.get_logger("bus")
        self.rejections = RateLimitedLog(self.log, period_s=5.0)
        self._stats: dict[tuple[str, str], Counters] = {}
        self._closeables: list[Subscription | RawSubscription | Queryable | PresenceWatch] = []
        self._publishers: dict[tuple[str, bool], Publisher] = {}
        self._closed = False

    async def __aenter__(self) -> Bus:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    @classmethod
    async def open(cls, config: BusConfig, vehicle: str) -> Bus:
        loop = asyncio.get_running_loop()
        try:
            # zenoh.open blocks while it connects; keep the loop (and signals) alive meanwhile.
            session = await asyncio.to_thread(zenoh.open, config.to_zenoh())
        except zenoh.ZError as exc:
            where = ", ".join(config.connect or config.listen) or "(no endpoint)"
            raise BusError(f"cannot open a Zenoh {config.mode} session on {where}: {exc}") from None
        return cls(session, vehicle, loop)

    def _counters(self, key: str, direction: str) -> Counters:
        c = self._stats.get((key, direction))
        if c is None:
            c = self._stats[(key, direction)] = Counters(key, direction)
        return c

    def _key(self, topic: Topic | QueryTopic, parts: dict[str, str]) -> str:
        missing = [p for p in topic.parts if p not in parts]
        if missing:
            return topic.pattern.format(vehicle=self.vehicle, **parts, **{p: "*" for p in missing})
        return topic.key(self.vehicle, **parts)

    # -- streams ---------------------------------------------------------------------------

    def publisher(self, topic: Topic[M], *, key: str | None = None, block: bool = False,
                  **parts: str) -> Publisher[M]:
        """The publisher of a topic on its key (its parts given, or the concrete `key`).

        `block` makes even a latest-only stream wait for the network rather than drop a
        sample under congestion: a replay must send every one.
        """
        key = key or topic.key(self.vehicle, **parts)
        pub = self._publishers.get((key, block))
        if pub is None:
            pub = self._publishers[(key, block)] = Publisher(self, topic, key, block)
        return pub

    def subscribe(self, topic: Topic[M], *, policy: Policy | None = None,
                  capacity: int | None = None, **parts: str) -> Subscription[M]:
        """Subscribe to a topic; key parts left out (e.g. `service`) match every instance.

        `policy` and `capacity` override the topic's for this subscriber alone: a recorder
        wants every sample of a stream the others only need the newest of.
        """
        return Subscription(self, topic, self._key(topic, parts), policy=policy,
                            capacity=capacity)

    def subscribe_raw(self, key_expr: str | None = None, *,
                      capacity: int = 65536) -> RawSubscription:
        """Every sample under `key_expr` (default: all of this vehicle's keys) that another
        session sent, undecoded."""
        return RawSubscription(self, key_expr or f"auv/{self.vehicle}/**", capacity)

    # -- queries ---------------------------------------------------------------------------

    async def query(
        self, topic: QueryTopic[Req, Rep], request: Req, *, timeout_s: float, **parts: str
    ) -> Rep:
        """Ask a queryable; the reply, or QueryFailed (error reply, nobody there, timeout)."""
        if type(request) is not topic.request:
            raise TypeError(f"{topic.name} takes {topic.request.__name__}")
        key = topic.key(self.vehicle, **parts)
        counters = self._counters(key, "query")
        replies: list[zenoh.Reply] = []
        done = self.loop.create_future()
        cancel = zenoh.CancellationToken()

        def on_reply(reply: zenoh.Reply) -> None:  # Zenoh's thread
            self.loop.call_soon_threadsafe(replies.append, reply)

        def on_done() -> None:  # Zenoh's thread: the query is finalised
            self.loop.call_soon_threadsafe(lambda: done.done() or done.set_result(None))

        started = time.monotonic()
        self.session.get(
            key,
            # Direct, so that `on_done` runs after the last reply: with Zenoh's indirect
            # callbacks the end of a query can overtake its replies.
            zenoh.handlers.Callback(on_reply, on_done, indirect=False),
            payload=encode(request),
            encoding=encoding_of(topic.request),
            timeout=timeout_s,
            target=zenoh.QueryTarget.BEST_MATCHING,
            cancellation_token=cancel,
        )
        try:
            await asyncio.wait_for(asyncio.shield(done), timeout_s + 1.0)
        except TimeoutError:
            pass
        except asyncio.CancelledError:
            cancel.cancel()
            raise
        await asyncio.sleep(0)  # let replies scheduled just before `done` land
        for reply in replies:
            ok = reply.ok
            if ok is not None:
                try:
                    msg = decode(topic.reply, ok.payload.to_bytes(), str(ok.encoding))
                except Rejected as exc:
                    counters.reject(exc.reason)
                    raise QueryFailed("bad_reply", exc.detail) from None
                counters.messages += 1
                return msg
        waited = time.monotonic() - started
        for reply in replies:
            err = reply.err
            if err is None:
                continue
            try:
                e = decode(QueryError, err.payload.to_bytes(), str(err.encoding))
            except Rejected:
                # Not from a queryable of ours: Zenoh itself reports its timeout this way.
                if waited >= timeout_s * 0.9:
                    break
                text = err.payload.to_bytes()[:200].decode(errors="replace")
                raise QueryFailed("error", text) from None
            counters.messages += 1
            raise QueryFailed(e.reason, e.detail)
        counters.reject("no_reply")
        if waited < timeout_s * 0.9:
            raise QueryFailed("no_queryable", f"nothing serves {key}")
        raise QueryFailed("timeout", f"no reply from {key} within {timeout_s:g} s")

    def queryable(self, topic: QueryTopic[Req, Rep], **parts: str) -> Queryable[Req, Rep]:
        return Queryable(self, topic, topic.key(self.vehicle, **parts))

    # -- presence --------------------------------------------------------------------------

    def declare_presence(self, service: str) -> zenoh.LivelinessToken:
        return self.session.liveliness().declare_token(
            PRESENCE.format(vehicle=self.vehicle, service=service)
        )

    def watch_presence(self) -> PresenceWatch:
        return PresenceWatch(self, self.vehicle)

    async def wait_for_presence(self, names: Iterable[str], timeout_s: float) -> list[str]:
        """Wait, at most `timeout_s` wall seconds, until the named services hold their
        liveliness tokens; the names still missing, sorted (empty: all are up)."""
        missing = set(names)
        if not missing:
            return []
        presence = self.watch_presence()
        try:
            async with asyncio.timeout(timeout_s):
                async for change in presence:
                    if change.alive:
                        missing.discard(change.service)
                    if not missing:
                        break
        except TimeoutError:
            pass
        finally:
            presence.close()
        return sorted(missing)

    # -- health and shutdown ---------------------------------------------------------------

    def counters(self) -> list[TopicCounters]:
        return [
            TopicCounters(
                key=c.key, direction=c.direction, messages=c.messages,
                rejected=dict(c.rejected), dropped=c.dropped,
            )
            for c in self._stats.values()
        ]

    async def close(self) -> None:
        """Wake every consumer, release every waiting Zenoh thread, close the session."""
        if self._closed:
            return
        self._closed = True
        for c in self._closeables:
            c.close()
        # Closing releases the GIL inside Zenoh; no callback of ours can block it for long,
        # since every channel is closed first.
        self.session.close()
