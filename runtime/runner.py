"""Running one service as a process: bus, clock, logs, health, signals, clean stop.

`serve()` opens the session, follows the mission clock, declares the service's presence,
publishes its health every second and forwards its logs, runs the service's `run()`, and
on SIGINT or SIGTERM (or when a supervising launcher goes away) stops all of it.
"""

from __future__ import annotations

import asyncio
import faulthandler
import os
import signal
import socket
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import structlog

from runtime import log as logging_setup
from runtime.bus import Bus, BusConfig, BusError
from runtime.clock import Clock, FollowerClock, WallClock
from runtime.service import Context, Service
from schemas.health import Health, ServiceState
from schemas.log import LogRecord
from schemas.system import CLOCK, HEALTH, LOG

HEALTH_PERIOD_WALL_S = 1.0  # health is for operators, not mission logic
LOG_FLUSH_WALL_S = 0.2
READY_WARN_WALL_S = 10.0  # a service not ready by then is probably missing ctx.ready()
# An event loop kept from its turns this long is stuck in a call (nothing a service
# does on its loop takes a second), and its stacks are dumped while it still is.
STALL_WALL_S = 5.0
STALL_CHECK_WALL_S = 1.0

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_CONFIG = 2  # bad parameters or endpoints: restarting would not help
EXIT_NO_BUS = 3


@dataclass
class ServiceConfig:
    name: str
    vehicle: str = "auv1"
    bus: BusConfig = field(default_factory=BusConfig)
    clock: Literal["sim", "wall"] = "sim"
    log_level: str = "info"
    supervised: bool = False  # started by `auv launch`: stop when its stdin closes


class _Health:
    def __init__(self, name: str) -> None:
        self.name = name
        self.state: ServiceState = "starting"
        self.started = time.monotonic()
        self.host = socket.gethostname()

    def record(self, bus: Bus, clock: Clock, ctx: Context | None) -> Health:
        clock = ctx.clock if ctx is not None else clock
        return Health(
            service=self.name, state=self.state, pid=os.getpid(), host=self.host,
            uptime_s=time.monotonic() - self.started,
            t_s=clock.now() if clock.ready else None,
            topics=bus.counters(), detail=ctx.detail[:500] if ctx else "",
        )


async def _publish_health(bus: Bus, health: _Health, clock: Clock, ctx_ref: list) -> None:
    pub = bus.publisher(HEALTH, service=health.name)
    while True:
        pub.put(health.record(bus, clock, ctx_ref[0] if ctx_ref else None))
        await asyncio.sleep(HEALTH_PERIOD_WALL_S)


async def _forward_logs(bus: Bus, tap: logging_setup.LogTap, name: str, vehicle: str) -> None:
    pub = bus.publisher(LOG, service=name)
    try:
        while True:
            _flush_logs(pub, tap, name, vehicle)
            await asyncio.sleep(LOG_FLUSH_WALL_S)
    finally:
        _flush_logs(pub, tap, name, vehicle)


_RECORD_KEYS = {"event", "level", "wall", "t_s", "service", "vehicle"}


def _flush_logs(pub: Any, tap: logging_setup.LogTap, name: str, vehicle: str) -> None:
    while tap.records:
        ev = tap.records.popleft()
        t = ev.get("t_s")
        pub.put(
            LogRecord(
                service=name, vehicle=vehicle, level=str(ev.get("level", "info")),
                event=str(ev.get("event", "")), wall=str(ev.get("wall", "")),
                t_s=t if isinstance(t, (int, float)) else None,
                fields=logging_setup.json_safe(
                    {k: v for k, v in ev.items() if k not in _RECORD_KEYS}
                ),
            )
        )


async def _warn_unless_ready(ctx: Context, log: Any) -> None:
    """A service that never says it is ready is never seen as up: say so, once."""
    await asyncio.sleep(READY_WARN_WALL_S)
    if not ctx.is_ready:
        log.warning("not_ready", waited_s=READY_WARN_WALL_S,
                    hint="the service has not called ctx.ready(): nobody sees it as up")


async def _watch_stalls(log: Any, dump: bool) -> None:
    """Re-armed every STALL_CHECK_WALL_S by the loop itself, faulthandler's own thread dumps
    every thread's stack to stderr (the run's log) once the loop has been away for
    STALL_WALL_S: where a blocked loop is stuck, mid-mission, with no signal needed. When it
    comes back, it says for how long. A process stopped and continued (SIGSTOP, Ctrl-Z) was
    away too, but not stuck: its stacks may still come out as it resumes; its log then says
    it was stopped."""
    loop = asyncio.get_running_loop()
    resumed_at = 0.0  # monotonic s of the last SIGCONT

    def on_continued() -> None:
        nonlocal resumed_at
        resumed_at = time.monotonic()

    loop.add_signal_handler(signal.SIGCONT, on_continued)
    try:
        while True:
            armed = time.monotonic()
            if dump:
                faulthandler.dump_traceback_later(STALL_WALL_S, file=sys.stderr)
            await asyncio.sleep(STALL_CHECK_WALL_S)
            away_s = time.monotonic() - armed
            if away_s < STALL_WALL_S:
                continue
            await asyncio.sleep(0.1)  # for a SIGCONT's handler, behind the timer in the loop
            if resumed_at >= armed:
                log.info("process_resumed", away_s=round(away_s, 1))
            else:
                log.warning("loop_stalled", away_s=round(away_s, 1),
                            hint="its stacks, dumped during the stall, are in the output"
                            if dump else "held in a call")
    finally:
        loop.remove_signal_handler(signal.SIGCONT)
        if dump:
            faulthandler.cancel_dump_traceback_later()


async def _watch_parent() -> None:
    """Return when stdin reaches EOF: the launcher that started us is gone."""
    loop = asyncio.get_running_loop()
    reader = asyncio.StreamReader()
    await loop.connect_read_pipe(lambda: asyncio.StreamReaderProtocol(reader), sys.stdin)
    while await reader.read(4096):
        pass


DUMP_STACKS = signal.SIGUSR1


class _Stop:
    """What stops a service before it ends by itself: SIGINT, SIGTERM or its launcher gone.
    Its task is cancelled once, and the first reason kept; once the service is winding down
    on its own, a late signal changes nothing."""

    def __init__(self) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._task = task
        self.reason: str | None = None
        self.finishing = False

    def request(self, why: str) -> None:
        if self.reason is None and not self.finishing:
            self.reason = why
            self._task.cancel()


class _Serving:
    """One service on an open session: the clock it keeps, the tasks beside it (health,
    logs, the stall watch, the clock's ticks, the launcher), and what it leaves at the end."""

    def __init__(self, service_cls: type[Service], config: ServiceConfig, bus: Bus,
                 tap: logging_setup.LogTap, log: Any, health: _Health) -> None:
        self.cls, self.config, self.bus = service_cls, config, bus
        self.tap, self.log, self.health = tap, log, health
        follow = config.clock == "sim" and not service_cls.owns_clock
        clock: Clock = FollowerClock() if follow else WallClock()
        self.clock = clock
        logging_setup.set_mission_time(lambda: clock.now() if clock.ready else None)
        self.ctx_ref: list[Context] = []
        # An observer leaves no trace on the vehicle's bus, and could not: it joins read-only.
        self.announce = not service_cls.observer
        self.tokens: list[Any] = []

    def on_ready(self) -> None:
        # Declared after the service's own subscriptions on the same session, so whoever
        # sees the token is already routed to them.
        self.health.state = "running"
        if self.announce:
            self.tokens.append(self.bus.declare_presence(self.config.name))
        self.log.info("service_ready")

    async def run(self, params: Any, stop: _Stop) -> None:
        """The service's own run(), once the clock is there, with the tasks beside it."""
        config, clock, log = self.config, self.clock, self.log
        async with asyncio.TaskGroup() as tg:
            aux = self._beside(tg, stop)
            try:
                if not clock.ready:
                    log.info("waiting_for_clock")
                    await clock.wait_ready()
                ctx = Context(name=config.name, service=self.cls, bus=self.bus, clock=clock,
                              log=log, on_ready=self.on_ready)
                self.ctx_ref.append(ctx)
                service = self.cls(ctx, params)
                log.info("service_started", pid=os.getpid(), clock=config.clock,
                         speed=clock.speed)
                if self.announce:
                    aux.append(tg.create_task(_warn_unless_ready(ctx, log)))
                    aux.append(tg.create_task(ctx.computing.renew()))
                await service.run()
                log.info("service_finished")
            finally:
                for t in aux:
                    t.cancel()

    def _beside(self, tg: asyncio.TaskGroup, stop: _Stop) -> list[asyncio.Task]:
        config, bus = self.config, self.bus
        # Dumped into a launcher's log, or a file; not over a terminal's display.
        dump = config.supervised or not sys.stderr.isatty()
        aux = [tg.create_task(_watch_stalls(self.log, dump))]
        if self.announce:
            aux += [
                tg.create_task(_publish_health(bus, self.health, self.clock, self.ctx_ref)),
                tg.create_task(_forward_logs(bus, self.tap, config.name, config.vehicle)),
            ]
        if isinstance(self.clock, FollowerClock):
            aux.append(tg.create_task(self.clock.follow(aiter(bus.subscribe(CLOCK)))))
        if config.supervised:
            parent = tg.create_task(_watch_parent())
            parent.add_done_callback(lambda t: t.cancelled() or stop.request("launcher_gone"))
            aux.append(parent)
        return aux

    async def leave(self) -> None:
        """Its last health and logs sent, its presence withdrawn, the session closed."""
        config, bus, health = self.config, self.bus, self.health
        if health.state != "failed":
            health.state = "stopped"
        try:
            if self.announce:
                bus.publisher(HEALTH, service=config.name).put(
                    health.record(bus, self.clock, self.ctx_ref[0] if self.ctx_ref else None)
                )
                _flush_logs(bus.publisher(LOG, service=config.name), self.tap, config.name,
                            config.vehicle)
        except Exception as exc:  # the bus may already be gone; the exit status still says it
            self.log.warning("final_health_not_sent", error=repr(exc))
        for token in self.tokens:
            token.undeclare()
        await bus.close()


async def serve(service_cls: type[Service], params: Any, config: ServiceConfig) -> int:
    """Run one service until it finishes or is told to stop; the process's exit status."""
    tap = logging_setup.LogTap()
    logging_setup.configure(
        service=config.name, vehicle=config.vehicle, level=config.log_level, tap=tap
    )
    # SIGUSR1: every thread's stack to stderr, from C, so even a loop stuck in a call shows
    # where (the launcher asks for it when a service will not stop).
    faulthandler.register(DUMP_STACKS, file=sys.stderr, all_threads=True)
    log = structlog.get_logger(config.name)
    health = _Health(config.name)
    loop = asyncio.get_running_loop()
    stop = _Stop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.request, signal.Signals(sig).name)

    try:
        bus = await Bus.open(config.bus, config.vehicle)
    except BusError as exc:
        log.error("bus_unavailable", error=str(exc))
        return EXIT_NO_BUS
    except asyncio.CancelledError:
        return EXIT_OK

    serving = _Serving(service_cls, config, bus, tap, log, health)
    status = EXIT_OK
    try:
        await serving.run(params, stop)
    except asyncio.CancelledError:
        if stop.reason is None:
            raise
        log.info("service_stopped", reason=stop.reason)
    except BaseExceptionGroup as group:  # a crash anywhere in the service
        status = EXIT_FAILED
        health.state = "failed"
        for exc in group.exceptions:
            log.error("service_failed", error=repr(exc), exc_info=exc)
    finally:
        stop.finishing = True
        await serving.leave()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
    return status
