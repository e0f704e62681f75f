"""A service's worker pool: the service's `nice` lowers its workers, never the service, and
a service that leaves is not held up by a worker mid-job."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from runtime import workers
from runtime.workers import WorkerPool

pytestmark = pytest.mark.timeout(60)


def own_niceness() -> int:
    return os.getpriority(os.PRIO_PROCESS, 0)


@pytest.mark.parametrize("service_nice, pool_nice", [(0, 0), (10, 0), (10, 5), (15, 10)])
async def test_the_workers_are_lowered_and_the_service_is_not(service_nice, pool_nice):
    before = own_niceness()
    workers.lower_workers(service_nice)
    try:
        async with WorkerPool(1, nice=pool_nice) as pool:
            in_worker = await pool.run(own_niceness)
    finally:
        workers.lower_workers(0)
    assert own_niceness() == before  # the service (this process) keeps its priority
    assert in_worker == min(before + service_nice + pool_nice, 19)


LEAVER = """
import asyncio, sys, time
from runtime.workers import WorkerPool

async def main():
    async with WorkerPool(1) as pool:
        await pool.warmed()
        job = asyncio.ensure_future(pool.run(time.sleep, 600))
        await asyncio.sleep(0.5)
        print("busy", flush=True)
        raise SystemExit(0)  # the service leaves with its worker mid-job

asyncio.run(main())
"""


def test_a_service_leaving_mid_job_is_not_held_by_its_worker():
    proc = subprocess.Popen([sys.executable, "-c", LEAVER], stdout=subprocess.PIPE, text=True,
                            cwd=os.path.dirname(os.path.dirname(workers.__file__)))
    try:
        assert proc.stdout.readline().strip() == "busy"
        # The job would take ten minutes; the service is gone long before.
        assert proc.wait(timeout=30) == 0
    finally:
        proc.kill()
        proc.wait()
