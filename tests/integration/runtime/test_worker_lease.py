"""A worker pool's jobs hold the service's compute lease while they run, whether they return,
raise or are cancelled; background jobs hold none; an error crosses as the type it was."""

from __future__ import annotations

import asyncio
import time

import pytest

from runtime.compute import ComputeTracker
from runtime.workers import WorkerPool
from schemas.compute import ComputeState
from services.planner import PlanError

pytestmark = pytest.mark.timeout(60)


def refuse(reason: str) -> None:
    raise PlanError(reason, "a test's refusal")


async def test_a_job_holds_the_lease_until_it_ends_however_it_ends():
    sent: list[ComputeState] = []
    track = ComputeTracker("svc", sent.append)
    async with WorkerPool(1, computing=track) as pool:
        assert await pool.run(sum, [1, 2]) == 3
        assert [s.jobs for s in sent] == [1, 0] and sent[0].what == "worker:sum"

        with pytest.raises(PlanError) as raised:
            await pool.run(refuse, "no_path")
        assert (raised.value.reason, raised.value.message) == ("no_path", "a test's refusal")
        assert [s.jobs for s in sent] == [1, 0, 1, 0]

        job = asyncio.ensure_future(pool.run(time.sleep, 30))
        await asyncio.sleep(0)  # the job starts
        assert track.jobs == 1
        job.cancel()
        with pytest.raises(asyncio.CancelledError):
            await job
        assert track.jobs == 0 and sent[-1].jobs == 0


async def test_a_background_job_holds_no_lease():
    sent: list[ComputeState] = []
    async with WorkerPool(1, computing=ComputeTracker("svc", sent.append)) as pool:
        assert await pool.run(sum, [1, 2], background=True) == 3
    assert sent == []
