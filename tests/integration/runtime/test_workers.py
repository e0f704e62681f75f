"""A service's worker pool: the service's `nice` lowers its workers, never the service."""

from __future__ import annotations

import os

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
