"""Structured concurrency for services: a main coroutine with daemons that live only as long
as it does, as a Trio nursery scopes its children.

A daemon is a loop that feeds state (a subscription copied into a core, a periodic status):
it has no end of its own. When the main coroutine returns, its daemons are cancelled; when a
daemon fails, the main coroutine is cancelled and the error is raised; cancelling the caller
cancels all of them.
"""

from __future__ import annotations

import asyncio
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


async def run_with_daemons(main: Coroutine[Any, Any, T], *daemons: Coroutine[Any, Any, Any]) -> T:
    """Await `main` with `daemons` running beside it; its result, once the daemons are gone."""
    async with asyncio.TaskGroup() as tg:
        tasks = [tg.create_task(d) for d in daemons]
        try:
            return await main
        finally:
            for t in tasks:
                t.cancel()


async def until_cancelled() -> None:
    """Wait until cancelled: a service whose work is done but that must stay up (to keep
    serving a retained message, or its health) until it is told to stop."""
    await asyncio.get_running_loop().create_future()
