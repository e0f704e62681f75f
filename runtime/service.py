"""The base of every service: its parameters, what it reads and writes, and `run()`.

A service subclasses Service, declares a pydantic `Params` model and the topics it `reads`
and `writes`, and implements one `async def run()` that owns its tasks. The Context it gets
holds the bus, the mission clock and a logger; it refuses topics the service did not
declare, so a service's surface is exactly what its class says. A service is announced to
the others (its liveliness token) only when it calls `ctx.ready()`, once it has subscribed
to what it reads and is able to serve: nobody needs to sleep to wait for it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar, Generic, TypeVar

from runtime.bus import Bus, Publisher, Queryable, Subscription
from runtime.clock import Clock
from runtime.compute import ComputeTracker
from runtime.log import set_mission_time
from schemas.base import Message, Model
from schemas.system import COMPUTE
from schemas.topic import Policy, QueryTopic, Topic

M = TypeVar("M", bound=Message)
Req = TypeVar("Req", bound=Message)
Rep = TypeVar("Rep", bound=Message)


class NoParams(Model):
    """A service without parameters."""


class UndeclaredTopic(Exception):
    pass


class Latest(Generic[M]):
    """The newest message of one topic, kept for its reader (as MOOS's InfoBuffer keeps each
    variable): no coroutine copies it, the subscription's latest-only channel holds it, and
    `value` takes whatever has come since the last look."""

    def __init__(self, sub: Subscription[M]) -> None:
        self._sub = sub
        self._value: M | None = None

    @property
    def value(self) -> M | None:
        """The newest message heard, or None before the first."""
        while True:
            try:
                self._value = self._sub.take_nowait()
            except IndexError:
                return self._value

    async def get(self) -> M:
        """The newest message, waiting for the first one if none has come yet."""
        value = self.value
        if value is None:
            value = self._value = await self._sub.next()
        return value


class Context:
    """What a running service may use. Built by the runner."""

    def __init__(self, *, name: str, service: type[Service], bus: Bus, clock: Clock,
                 log: Any, on_ready: Callable[[], None] | None = None) -> None:
        self.name = name
        self.vehicle = bus.vehicle
        self.bus = bus
        self.clock = clock
        self.log = log
        self.detail = ""  # a short status line that goes into the health record
        self._reads = {t.name for t in service.reads}
        self._writes = {t.name for t in service.writes}
        self._service = service.__name__
        self._on_ready = on_ready
        self.is_ready = False
        compute = bus.publisher(COMPUTE, service=name)
        self.computing = ComputeTracker(name, compute.put)
        """`with ctx.computing("plan"): ...` around heavy work: a simulated clock then runs
        mission time at the vehicle computer's speed meanwhile."""

    def ready(self) -> None:
        """Say that the service has subscribed to what it reads and can serve: only now is it
        announced to the others (its liveliness token). Later calls do nothing.

        A service on the mission clock is built only once the clock ticks, so it is ready only
        after its owner has started ticking (the frontseat ticks, paused, while it waits for
        its crew to be ready)."""
        if not self.is_ready:
            self.is_ready = True
            if self._on_ready is not None:
                self._on_ready()

    def use_clock(self, clock: Clock, now: Callable[[], float] | None = None) -> None:
        """For the clock's owner: make `clock` the mission clock of this process; its logs
        and health records are stamped with `now()` (default: the clock's time)."""
        self.clock = clock
        stamp = now or clock.now
        set_mission_time(lambda: stamp() if clock.ready else None)

    def _check(self, topic: Topic | QueryTopic, declared: set[str], verb: str) -> None:
        if topic.name not in declared:
            raise UndeclaredTopic(
                f"{self._service} {verb} {topic.name!r} but does not declare it in "
                f"{'reads' if declared is self._reads else 'writes'}"
            )

    def publisher(self, topic: Topic[M], **parts: str) -> Publisher[M]:
        self._check(topic, self._writes, "publishes")
        return self.bus.publisher(topic, **parts)

    def subscribe(self, topic: Topic[M], *, policy: Policy | None = None,
                  capacity: int | None = None, **parts: str) -> Subscription[M]:
        """`policy` and `capacity` override the topic's for this service alone (Bus.subscribe)."""
        self._check(topic, self._reads, "subscribes to")
        return self.bus.subscribe(topic, policy=policy, capacity=capacity, **parts)

    def latest(self, topic: Topic[M], **parts: str) -> Latest[M]:
        """Subscribe now and keep only the newest message for the reader: `.value`, or
        `await .get()` for the first."""
        self._check(topic, self._reads, "subscribes to")
        missing = [p for p in topic.parts if p not in parts]
        if missing:  # a wildcard has many newest messages, one per key
            raise ValueError(f"latest({topic.name}) keeps one key: give {', '.join(missing)}")
        return Latest(self.bus.subscribe(topic, policy=Policy.LATEST, capacity=1, **parts))

    async def query(self, topic: QueryTopic[Req, Rep], request: Req, *, timeout_s: float,
                    **parts: str) -> Rep:
        self._check(topic, self._reads, "queries")
        return await self.bus.query(topic, request, timeout_s=timeout_s, **parts)

    def queryable(self, topic: QueryTopic[Req, Rep], **parts: str) -> Queryable[Req, Rep]:
        self._check(topic, self._writes, "serves")
        return self.bus.queryable(topic, **parts)


class Service:
    """Subclass this; the runner constructs it with a Context and validated Params."""

    #: The default instance name (a launch file may give another).
    name: ClassVar[str] = ""
    #: The parameters, validated from the launch file or `--param` before the service starts.
    Params: ClassVar[type[Model]] = NoParams
    #: Topics (and query topics) it subscribes to or queries.
    reads: ClassVar[tuple[Topic | QueryTopic, ...]] = ()
    #: Topics it publishes, and query topics it serves.
    writes: ClassVar[tuple[Topic | QueryTopic, ...]] = ()
    #: True for the one service that owns the mission clock (the frontseat): it is not made
    #: to wait for a clock; it gets wall time until it calls `ctx.use_clock`.
    owns_clock: ClassVar[bool] = False
    #: True for a watcher from outside (a monitor): it joins with the read-only identity and
    #: leaves no trace on the vehicle's bus (no presence token, health or log records).
    observer: ClassVar[bool] = False

    def __init__(self, ctx: Context, params: Any) -> None:
        self.ctx = ctx
        self.params = params
        self.log = ctx.log

    async def run(self) -> None:
        """The whole service: returns when it is done, is cancelled to stop."""
        raise NotImplementedError
