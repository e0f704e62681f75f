"""Spawned worker processes for a service's CPU-heavy work (detection, planning), so its event
loop, health and clock go on meanwhile.

Spawned, not forked: the service runs Zenoh's threads, which a fork would copy mid-flight.
Each worker ignores Ctrl-C (the service shuts the pool down in order), may run at a lower
priority, is killed by the kernel if the service dies (so no worker outlives it), keeps none
of the service's output pipes, and is warmed up as soon as the pool opens, so the first real
job does not pay for imports. A job holds the service's compute lease while it runs (see
runtime.compute), unless it is background work that nothing waits for.
"""

from __future__ import annotations

import asyncio
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

import structlog

from runtime.compute import ComputeTracker

T = TypeVar("T")

_PR_SET_PDEATHSIG = 1
# Added to every pool's own niceness: a service's `--nice` (its launch file's `nice`) lowers
# its workers, never the service itself, which must go on speaking on the bus, renewing its
# compute lease and answering signals however busy the host.
_service_nice = 0


def lower_workers(nice: int) -> None:
    """Run this process's worker pools `nice` lower (0-19 in all)."""
    global _service_nice
    _service_nice = nice


def _worker_init(service_pid: int, tie: bool, nice: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A worker says what it has to say through its results: it must not hold the service's
    # output pipes, or whoever reads them would wait for it too.
    quiet = os.open(os.devnull, os.O_WRONLY)
    os.dup2(quiet, 1)
    os.dup2(quiet, 2)
    os.close(quiet)
    if tie and sys.platform.startswith("linux"):
        # The service's death (even SIGKILL) kills the worker: a pool must not outlive it.
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != service_pid:  # it died before the line above took effect
            os._exit(1)
    if nice:
        os.nice(nice)


class WorkerPool:
    """`async with WorkerPool(n, warm_up=f) as pool: await pool.run(fn, *args)`; a service
    gets its own from `ctx.worker_pool(n, ...)`, whose jobs hold its compute lease.

    `warm_up` runs once in each worker when the pool opens; `await pool.warmed()` waits for
    it. A warm-up that fails is logged, not raised: the worker still serves. The warm-up holds
    no lease: a service warms up before it says it is ready.
    """

    def __init__(self, workers: int = 1, *, warm_up: Callable[[], Any] | None = None,
                 nice: int = 0, name: str = "workers",
                 computing: ComputeTracker | None = None) -> None:
        if workers < 1:
            raise ValueError("a pool has at least one worker")
        self._workers = workers
        self._warm_up = warm_up
        self._nice = nice
        self._computing = computing
        self._log = structlog.get_logger(name)
        self._pool: ProcessPoolExecutor | None = None
        self._warming: list[asyncio.Future] = []

    async def __aenter__(self) -> WorkerPool:
        # The kernel's parent-death signal follows the thread that started the worker, and
        # workers start on the thread that submits: only the main thread lives as long as
        # the service.
        tie = threading.current_thread() is threading.main_thread()
        self._pool = ProcessPoolExecutor(
            max_workers=self._workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(os.getpid(), tie, min(self._nice + _service_nice, 19)))
        if self._warm_up is not None:
            loop = asyncio.get_running_loop()
            self._warming = [loop.run_in_executor(self._pool, self._warm_up)
                             for _ in range(self._workers)]
            for fut in self._warming:
                fut.add_done_callback(self._warmed_one)
        return self

    async def __aexit__(self, *exc: object) -> None:
        for fut in self._warming:
            fut.cancel()
        assert self._pool is not None
        # A job still running is no use to a service that is leaving, and the executor's
        # exit hook would wait for it (minutes, for a detection starved on a loaded host):
        # its worker is stopped.
        busy = list((self._pool._processes or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in busy:
            if proc.is_alive():
                proc.terminate()

    def _warmed_one(self, fut: asyncio.Future) -> None:
        if not fut.cancelled() and fut.exception() is not None:
            self._log.warning("warm_up_failed", error=repr(fut.exception()))

    async def warmed(self) -> None:
        """Return once every worker has run its warm-up (or failed it)."""
        await asyncio.gather(*self._warming, return_exceptions=True)

    async def run(self, fn: Callable[..., T], *args: Any, background: bool = False) -> T:
        """`fn(*args)` in a worker; `fn` and its arguments must be picklable, and so must what
        it returns or raises (an exception is raised here as the worker raised it).

        The job holds the compute lease until it ends, however it ends. `background`: work
        that nothing waits for (the detector's refits as the survey goes), which holds no
        lease, so a simulated clock runs on at its own speed meanwhile."""
        assert self._pool is not None, "use the pool inside `async with`"
        job = asyncio.get_running_loop().run_in_executor(self._pool, fn, *args)
        if background or self._computing is None:
            return await job
        with self._computing(f"worker:{getattr(fn, '__name__', 'job')}"):
            return await job
