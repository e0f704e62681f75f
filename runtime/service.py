"""The base of every service: its parameters, what it reads and writes, and `run()`.

A service subclasses Service, declares a pydantic `Params` model and the topics it `reads`
and `writes`, and implements one `async def run()` that owns its tasks. The Context it gets
holds the bus, the mission clock and a logger; it refuses topics the service did not
declare, so a service's surface is exactly what its class says. A service is announced to
the others (its liveliness token) only when it calls `ctx.ready()`, once it has subscribed
to what it reads and is able to serve: nobody needs to sleep to wait for it.

The Context holds the service's compute lease (runtime.compute) for it while a query it
serves is being handled, while a query it asks waits for its reply, and while a job of its
worker pool (`ctx.worker_pool`) runs; `ctx.computing` is for the service's own exceptions.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any, ClassVar, Generic, TypeVar

from runtime.bus import Bus, Publisher, Queryable, Subscription
from runtime.clock import Clock
from runtime.compute import ComputeTracker
from runtime.log import set_mission_time
from runtime.workers import WorkerPool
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


class ServedQueries(Generic[Req, Rep]):
    """A service's queryable (`ctx.queryable`): each handler holds the compute lease while it
    runs, from the query taken to its reply (or refusal, or error) made."""

    def __init__(self, queryable: Queryable[Req, Rep], computing: ComputeTracker) -> None:
        self.queryable = queryable
        self._computing = computing
        self._what = f"serve:{queryable.topic.name}"

    async def serve(self, handler: Callable[[Req], Awaitable[Rep]], *,
                    concurrency: int = 4) -> None:
        """Answer queries until cancelled, up to `concurrency` at once (Queryable.serve)."""

        async def leased(request: Req) -> Rep:
            with self._computing(self._what):
                return await handler(request)

        await self.queryable.serve(leased, concurrency=concurrency)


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
        """The compute lease, for what the defaults do not cover: `ctx.computing.hold("what",
        busy)` or `with ctx.computing("what"): ...`. A simulated clock runs mission time at
        the vehicle computer's speed while it is held."""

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
        """Ask and wait for the reply (Bus.query), holding the compute lease until it comes
        or the query fails: the asker waits on computing, the hops there and back included."""
        self._check(topic, self._reads, "queries")
        with self.computing(f"ask:{topic.name}"):
            return await self.bus.query(topic, request, timeout_s=timeout_s, **parts)

    def queryable(self, topic: QueryTopic[Req, Rep], **parts: str) -> ServedQueries[Req, Rep]:
        self._check(topic, self._writes, "serves")
        return ServedQueries(self.bus.queryable(topic, **parts), self.computing)

    def worker_pool(self, workers: int = 1, *, warm_up: Callable[[], Any] | None = None,
                    nice: int = 0) -> WorkerPool:
        """The service's pool of worker processes (WorkerPool): each job holds the compute
        lease while it runs, unless it is run as `background`."""
        return WorkerPool(workers, warm_up=warm_up, nice=nice, name=self.name,
                          computing=self.computing)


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

    @classmethod
    def mission_params(cls, setup: Any) -> dict[str, Any]:
        """The parameters this service takes from a mission, given its setup (the
        application's own type: the runtime knows none of the vehicle's schemas); they
        override the launch file's. Nothing by default."""
        return {}

    def __init__(self, ctx: Context, params: Any) -> None:
        self.ctx = ctx
        self.params = params
        self.log = ctx.log

    async def run(self) -> None:
        """The whole service: returns when it is done, is cancelled to stop."""
        raise NotImplementedError
