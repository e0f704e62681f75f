"""Before mission time begins, the clock's owner (a frontseat: ours, or the DUNE bridge) waits,
its clock paused, until the services named are up: each is announced only once subscribed,
and a backseat that misses the first pings misses data."""

from __future__ import annotations

import asyncio
from typing import Any

from runtime.clock import MasterClock
from runtime.tasks import run_with_daemons
from schemas.system import CLOCK


async def wait_for_crew(ctx: Any, clock: MasterClock, names: list[str], timeout_s: float,
                        tick_period_s: float, log: Any) -> None:
    """Paused ticks meanwhile (every `tick_period_s`, wall), so that followers know mission
    time has not begun."""
    if not names:
        return
    ticks = ctx.publisher(CLOCK)

    async def pause_ticks() -> None:
        while True:
            ticks.put(clock.tick(0.0, paused=True))
            await asyncio.sleep(tick_period_s)

    log.info("waiting_for_services", services=sorted(names))
    missing = await run_with_daemons(ctx.bus.wait_for_presence(names, timeout_s), pause_ticks())
    if missing:
        log.warning("services_missing", services=missing, waited_s=timeout_s)
