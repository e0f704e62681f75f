"""The launcher: a router in this process, each service in its own, supervised.

`auv launch FILE` opens a Zenoh router (a session in router mode, so there is no separate
binary), starts every service of the launch file as `auv service NAME` in its own process
group, forwards their logs, restarts them per policy with back-off, and on Ctrl-C or
SIGTERM stops them in reverse order (SIGINT, then SIGTERM, then SIGKILL). A service's exit
is seen at once (a pidfd, not its pipes, which a worker may still hold), and its group goes
with it. A service started here also stops by itself if the launcher dies, since its stdin
closes; what a killed launcher leaves, the next one on that endpoint ends (`security.Claim`).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import structlog

from runtime import plugins, security
from runtime.bus import Bus, BusConfig, BusError
from runtime.runner import DUMP_STACKS, EXIT_CONFIG
from runtime.service import Service
from schemas.files import FileError
from schemas.launch import LaunchFile, ServiceSpec
from schemas.security import TlsFiles
from schemas.system import CLOCK, PRESENCE, SYSTEM_TOPICS
from schemas.topic import QueryTopic, Topic

TERM_GRACE_WALL_S = 3.0  # after SIGTERM, before SIGKILL
STACKS_WAIT_WALL_S = 1.0  # for a stuck service to write its stacks before SIGTERM
DRAIN_WALL_S = 1.0  # after a service exits, its last output is read this long at most
# What stops a launcher cleanly (a closed terminal too); only SIGKILL leaves anything, for the
# next launcher on the endpoint to clean up.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def local_endpoint(endpoint: str) -> str:
    """The endpoint a local process connects to for a router listening on `endpoint`."""
    for wildcard in ("0.0.0.0", "[::]"):
        endpoint = endpoint.replace(wildcard, "127.0.0.1")
    return endpoint


def local_connect(listen: list[str]) -> list[str]:
    """Where this machine's processes join a router listening on `listen`: plain loopback
    when there is one, since TLS is for whoever joins from elsewhere."""
    local = [local_endpoint(ep) for ep in listen]
    plain = [ep for ep in local if not ep.startswith("tls/") and security.is_loopback(ep)]
    return plain or local


def attach_hint(listen: list[str]) -> str:
    """What an operator types to watch a router listening on `listen`: here, and elsewhere."""
    here = local_connect(listen)[0]
    lines = [f"watch it: auv monitor --connect {here}"]
    remote = [ep for ep in listen if ep.startswith("tls/")]
    if remote:
        port = remote[0].rpartition(":")[2]
        monitor_only = security.monitor_file(security.credentials_file(here))
        lines.append(f"from another host: copy {monitor_only} there, then auv monitor "
                     f"--connect tls/<this host>:{port} --credentials FILE")
    return "\n  ".join(lines)


def access_of(cls: type[Service], name: str, vehicle: str) -> security.Access:
    """What a service may send, from what its class declares: the topics it writes and its
    own health, log and compute records; the queries it serves and those it reads; its
    presence token."""
    def key(t: Topic | QueryTopic) -> str:
        return t.pattern.format(vehicle=vehicle,
                                **{f: name if f == "service" else "*" for f in t.parts})

    return security.Access(
        publishes=tuple(key(t) for t in (*cls.writes, *SYSTEM_TOPICS)
                        if isinstance(t, Topic) and (t in cls.writes or t is not CLOCK)),
        serves=tuple(key(q) for q in cls.writes if isinstance(q, QueryTopic)),
        asks=tuple(key(q) for q in cls.reads if isinstance(q, QueryTopic)),
        tokens=(PRESENCE.format(vehicle=vehicle, service=name),))


def service_classes(launch: LaunchFile) -> dict[str, type[Service]]:
    """Each service's class, by instance name: plugins.ServiceNotFound (MissingExtra when it
    needs an extra that is not installed) for the first that cannot be loaded, so that a
    command refuses before it opens a router or builds anything."""
    return {spec.name: plugins.load(spec.service) for spec in launch.services}


def service_command(spec: ServiceSpec, launch: LaunchFile, connect: list[str]) -> list[str]:
    cmd = [sys.executable, "-m", "runtime", "service", spec.service, "--name", spec.name,
           "--vehicle", launch.vehicle, "--clock", spec.clock or launch.clock,
           "--log-level", launch.log_level, "--params", json.dumps(spec.params),
           "--supervised"]
    for ep in spec.connect or connect:
        cmd += ["--connect", ep]
    if spec.nice:
        cmd += ["--nice", str(spec.nice)]
    return cmd


@dataclass(frozen=True)
class Restart:
    """A service that died: started again, or (`restarted` False) left stopped."""

    service: str
    wall_s: float  # time.monotonic() of the death
    exit_code: int
    reason: str
    restarted: bool = True


def exit_text(code: int) -> str:
    """An exit status in words: a signal by its name."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


async def wait_exit(proc: asyncio.subprocess.Process, timeout_s: float | None = None) -> int | None:
    """Wait until `proc` has exited, at most `timeout_s` wall seconds; its exit status (as
    asyncio gives it: -N for signal N), or None on the timeout. asyncio's own wait() also
    waits for the pipes to close, which never happens while a grandchild holds them; the
    pidfd says the moment the process itself ends."""
    if proc.returncode is not None:
        return proc.returncode
    loop = asyncio.get_running_loop()
    try:
        fd = os.pidfd_open(proc.pid)
    except OSError:
        fd = None  # already reaped: asyncio has its status
    try:
        if fd is not None:
            gone = loop.create_future()
            loop.add_reader(fd, lambda: gone.done() or gone.set_result(None))
            try:
                await asyncio.wait_for(gone, timeout_s)
            except TimeoutError:
                return None
            finally:
                loop.remove_reader(fd)
            try:  # read the status, leaving the reaping to asyncio's child watcher
                info = os.waitid(  # noqa: ASYNC222 - it has exited: this returns at once
                    os.P_PIDFD, fd, os.WEXITED | os.WNOWAIT)
            except ChildProcessError:
                info = None
            if info is not None:
                return -info.si_status if info.si_code in (os.CLD_KILLED, os.CLD_DUMPED) \
                    else info.si_status
        # Reaped already: the watcher hands the status to the loop a moment later.
        while proc.returncode is None:  # noqa: ASYNC110 - no event to wait on
            await asyncio.sleep(0.005)
        return proc.returncode
    finally:
        if fd is not None:
            os.close(fd)


def kill_group(pgid: int) -> None:
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


@dataclass
class Child:
    spec: ServiceSpec
    proc: asyncio.subprocess.Process | None = None
    starts: int = 0
    restarts: int = 0  # since the last stable run
    stopping: bool = False
    last_exit: int | None = None
    history: list[int] = field(default_factory=list)  # pids, in start order

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.returncode is None


class Supervisor:
    """Starts, watches, restarts and stops the services of one launch file."""

    def __init__(
        self,
        launch: LaunchFile,
        *,
        listen: list[str] | None = None,
        out: IO[str] | None = None,
        on_child_line: Callable[[str, dict[str, Any]], None] | None = None,
        tls: TlsFiles | None = None,
        claim: security.Claim | None = None,
        clients: dict[str, security.Access] | None = None,
    ) -> None:
        self.launch = launch
        self.listen = listen or (launch.router.listen if launch.router else [])
        self.tls = tls
        self._claim = claim  # the router's endpoint, taken by `auv run` before it clears files
        self.credentials: Path | None = None  # the router's, while it runs
        self.clients = clients or {}  # identities for clients that are not services (`auv run`)
        self._own: set[str] = set()  # the services that join as themselves
        self.out = out or sys.stderr
        self.on_child_line = on_child_line
        self.log = structlog.get_logger("launch")
        self.children = [Child(spec) for spec in launch.services]
        self.restarts: list[Restart] = []  # every restart, in order
        self.on_restart: Callable[[Restart], None] | None = None
        self.ended: tuple[str, int] | None = None  # the `ends_launch` service's name and exit
        self.finished = asyncio.Event()  # an `ends_launch` service exited on its own
        self.router_ready = asyncio.Event()  # the router listens: clients may join
        self.finish_status = 0
        self._stopping = False

    @property
    def connect(self) -> list[str]:
        if self.launch.router is None:
            return self.launch.connect
        return local_connect(self.listen)

    async def run(self) -> int:
        """Supervise until cancelled or until an `ends_launch` service is done."""
        router: Bus | None = None
        if self.launch.router is not None:
            try:
                security.check_listen(self.listen, self.tls)
                if self._claim is None:
                    self._claim = security.Claim(self.connect[0])
                if any(self._claim.leftovers.values()):
                    self.log.warning("cleaned_up_after_a_dead_launcher", **self._claim.leftovers)
                access = dict(self.clients)
                for child in self.children:
                    cls = plugins.load(child.spec.service)
                    if not cls.observer:  # an observer joins as the monitor
                        access[child.spec.name] = access_of(cls, child.spec.name,
                                                            self.launch.vehicle)
                self._own = set(access) - set(self.clients)
                self.credentials = security.create(
                    self._claim, self.launch.vehicle, self.listen,
                    tls_root_ca=self.tls.ca if self.tls else None, services=sorted(access))
                conf = security.router_config(self.credentials, self.tls, access)
                router = await Bus.open(
                    BusConfig(mode="router", listen=tuple(self.listen), extra=conf),
                    self.launch.vehicle,
                )
            except (BusError, security.SecurityError, FileError, OSError,
                    plugins.ServiceNotFound) as exc:
                self.log.error("router_failed", error=str(exc))
                self._forget_credentials()
                return EXIT_CONFIG
            self.log.info("router_listening", endpoints=self.listen,
                          credentials=str(self.credentials))
        self.router_ready.set()
        try:
            async with asyncio.TaskGroup() as tg:
                if router is not None:
                    tg.create_task(self._watch_presence(router))
                for child in self.children:
                    tg.create_task(self._keep_running(child))
                try:
                    await self.finished.wait()
                finally:
                    await self.stop_all()
                    raise _Stopped
        except* _Stopped:
            pass
        finally:
            if router is not None:
                await router.close()
            self._forget_credentials()
        return self.finish_status

    def _forget_credentials(self) -> None:
        """The passwords die with the router: no stale secrets are left behind."""
        if self._claim is not None:
            self._claim.release()
            self._claim = None

    async def _watch_presence(self, bus: Bus) -> None:
        async for change in bus.watch_presence():
            self.log.info("service_up" if change.alive else "service_down",
                          instance=change.service)

    # -- one child -------------------------------------------------------------------------

    async def _keep_running(self, child: Child) -> None:
        spec = child.spec
        delay = spec.restart_delay_s
        while not child.stopping:
            started = time.monotonic()
            code = await self._run_once(child)
            if child.stopping:
                return
            ran_s = time.monotonic() - started
            if spec.ends_launch:
                self.log.info("launch_finishing", instance=spec.name, exit_code=code)
                self.finish_status = 0 if code == 0 else 1
                self.ended = (spec.name, code)
                self.finished.set()
                return
            if ran_s >= spec.stable_after_s:
                child.restarts, delay = 0, spec.restart_delay_s
            if code == EXIT_CONFIG:
                self.log.error("service_misconfigured", instance=spec.name, exit_code=code)
                self._died(spec.name, code, "misconfigured")
                return
            if spec.restart == "never" or (spec.restart == "on-failure" and code == 0):
                self.log.info("service_exited", instance=spec.name, exit_code=code)
                if code != 0:
                    self._died(spec.name, code, "its policy is never to restart")
                return
            if child.restarts >= spec.max_restarts:
                self.log.error("service_given_up", instance=spec.name, exit_code=code,
                               restarts=child.restarts)
                self._died(spec.name, code, f"given up after {child.restarts} restarts")
                return
            child.restarts += 1
            restart = Restart(spec.name, time.monotonic(), code, exit_text(code))
            self.restarts.append(restart)
            if self.on_restart is not None:
                self.on_restart(restart)
            self.log.warning("service_restarting", instance=spec.name, exit_code=code,
                             why=restart.reason, in_s=round(delay, 2), restart=child.restarts)
            await asyncio.sleep(delay)
            delay = min(delay * 2, spec.max_restart_delay_s)

    def _died(self, name: str, code: int, why_not: str) -> None:
        """A death that is not followed by a restart: said all the same."""
        death = Restart(name, time.monotonic(), code, f"{exit_text(code)}; not restarted: "
                        f"{why_not}", restarted=False)
        self.restarts.append(death)
        if self.on_restart is not None:
            self.on_restart(death)

    async def _run_once(self, child: Child) -> int:
        spec = child.spec
        env = {**os.environ, **spec.env}
        if self.credentials is not None:
            # Its own identity alone; an observer the monitor's.
            env["AUV_CREDENTIALS"] = str(
                security.service_file(self.credentials, spec.name) if spec.name in self._own
                else security.monitor_file(self.credentials))
        proc = await asyncio.create_subprocess_exec(
            *service_command(spec, self.launch, self.connect),
            stdin=asyncio.subprocess.PIPE,
            stdout=asyncio.subprocess.PIPE,
            stderr=asyncio.subprocess.PIPE,
            env=env,
            start_new_session=True,  # its own process group: signals reach it alone
        )
        child.proc = proc
        child.starts += 1
        child.history.append(proc.pid)
        if self._claim is not None:
            self._claim.note_group(proc.pid)
        self.log.info("service_spawned", instance=spec.name, pid=proc.pid, start=child.starts)
        try:
            async with asyncio.TaskGroup() as tg:
                assert proc.stdout is not None and proc.stderr is not None
                reading = [tg.create_task(self._forward(spec.name, proc.stdout)),
                           tg.create_task(self._forward(spec.name, proc.stderr))]
                code = await wait_exit(proc)
                assert code is not None
                # Whatever it started dies with it (a worker pool, and its hold on the pipes).
                kill_group(proc.pid)
                _, late = await asyncio.wait(reading, timeout=DRAIN_WALL_S)
                for t in late:
                    t.cancel()
        except BaseException:
            # Cancelled while it runs: never leave it behind.
            await self._terminate(child)
            raise
        finally:
            if self._claim is not None:
                self._claim.forget_group(proc.pid)
        child.last_exit = code
        return code

    async def _forward(self, name: str, stream: asyncio.StreamReader) -> None:
        while True:
            try:
                line = await stream.readline()
            except ValueError:  # a line longer than the buffer: pass a piece of it
                line = await stream.read(65536)
            if not line:
                return
            text = line.decode(errors="replace").rstrip("\n")
            record: dict[str, Any] | None = None
            if text.startswith("{"):
                try:
                    parsed = json.loads(text)
                    record = parsed if isinstance(parsed, dict) else None
                except ValueError:
                    record = None
            if record is None:
                record = {"event": "output", "service": name, "line": text}
                text = json.dumps(record)
            if self.on_child_line is not None:
                self.on_child_line(name, record)
            self.out.write(text + "\n")
            self.out.flush()

    # -- stopping --------------------------------------------------------------------------

    async def _terminate(self, child: Child) -> int | None:
        """SIGINT, wait; SIGTERM, wait; SIGKILL. To the child's whole process group. Its exit
        status, from the process itself (asyncio's `returncode` may come a moment later)."""
        proc = child.proc
        if proc is None or proc.returncode is not None:
            return None if proc is None else proc.returncode
        steps = ((signal.SIGINT, child.spec.stop_timeout_s), (signal.SIGTERM, TERM_GRACE_WALL_S),
                 (signal.SIGKILL, None))
        for sig, wait_s in steps:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            if await wait_exit(proc, wait_s) is not None:
                break
            self.log.warning("service_stop_slow", instance=child.spec.name, signal=sig.name)
            if sig is signal.SIGINT:
                # Deaf to Ctrl-C: its event loop is stuck somewhere. Its stacks say where
                # (the service alone: its workers would die of the signal).
                with contextlib.suppress(ProcessLookupError):
                    os.kill(proc.pid, DUMP_STACKS)
                await asyncio.sleep(STACKS_WAIT_WALL_S)
        code = await wait_exit(proc)
        # Anything it started and left in its group goes too.
        kill_group(proc.pid)
        return code

    async def stop_all(self) -> None:
        """Stop every service, last started first; each one fully before the next."""
        if self._stopping:
            return
        self._stopping = True
        for child in self.children:
            child.stopping = True
        for child in reversed(self.children):
            if child.running:
                self.log.info("service_stopping", instance=child.spec.name, pid=child.proc.pid)
                code = await self._terminate(child)
                self.log.info("service_ended", instance=child.spec.name, exit_code=code)


class _Stopped(Exception):
    pass


async def launch(launch_file: LaunchFile, *, listen: list[str] | None = None,
                 tls: TlsFiles | None = None) -> int:
    """`auv launch`: supervise until Ctrl-C, SIGTERM, or an `ends_launch` service ends."""
    loop = asyncio.get_running_loop()
    sup = Supervisor(launch_file, listen=listen, tls=tls)
    if sup.launch.router is not None:
        print(f"auv launch: router on {', '.join(sup.listen)}\n  {attach_hint(sup.listen)}",
              file=sys.stderr, flush=True)
    task = asyncio.current_task()
    assert task is not None
    stopped_by: list[str] = []

    def on_signal(name: str) -> None:
        if not stopped_by:
            stopped_by.append(name)
            sup.log.info("launch_stopping", signal=name)
            sup.finished.set()

    for sig in STOP_SIGNALS:
        loop.add_signal_handler(sig, on_signal, signal.Signals(sig).name)
    try:
        return await sup.run()
    finally:
        for sig in STOP_SIGNALS:
            loop.remove_signal_handler(sig)
