"""A service telling the vehicle that it is computing (planning, detecting): the compute lease.

A simulated clock owner listens, and runs mission time at the speed the vehicle's own computer
would take while any computation is under way: on a fast-forward simulation one second of
planning then costs the mission what it costs in the water. The state is sent on every change
and renewed while work goes on, so a service that dies mid-computation lets time run on.

The runtime holds the lease itself around what a service computes in the usual ways: a job in
its worker pool, a query it serves (while the handler runs) and a query it asks (until the
reply comes). A service holds it itself only for its exceptions, with `hold` or as a block.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from schemas.compute import ComputeState

RENEW_WALL_S = 0.5
LEASE_WALL_S = 2.0  # four renewals may be missed before the state lapses


class ComputeTracker:
    """One service's lease: held while any computation or hold is under way.

    `with tracker("what"):` counts one computation for the block, however it ends (returned,
    raised or cancelled); blocks nest and overlap, and the lease is held while any is open.
    `hold("what", busy)` says that a piece of work that is not one block of code is (or is no
    longer) under way; a hold is on or off, never counted, and is apart from the blocks of the
    same name. Every change is sent at once.
    """

    def __init__(self, service: str, send: Callable[[ComputeState], None]) -> None:
        self._service = service
        self._send = send
        self._blocks: dict[str, int] = {}  # what: blocks open
        self._holds: set[str] = set()

    @property
    def jobs(self) -> int:
        """Computations under way: open blocks and holds."""
        return sum(self._blocks.values()) + len(self._holds)

    def state(self) -> ComputeState:
        what = ",".join(sorted({k for k, n in self._blocks.items() if n} | self._holds))
        return ComputeState(service=self._service, jobs=self.jobs, what=what[:64],
                            lease_s=LEASE_WALL_S)

    @contextmanager
    def __call__(self, what: str) -> Iterator[None]:
        self._blocks[what] = self._blocks.get(what, 0) + 1
        self._send(self.state())
        try:
            yield
        finally:
            self._blocks[what] -= 1
            if not self._blocks[what]:
                del self._blocks[what]
            self._send(self.state())

    def hold(self, what: str, busy: bool) -> None:
        """Say that `what` is (or is no longer) under way; said only when it changes."""
        if (what in self._holds) == busy:
            return
        if busy:
            self._holds.add(what)
        else:
            self._holds.discard(what)
        self._send(self.state())

    async def renew(self) -> None:
        """Re-send the state while a computation goes on, until cancelled."""
        while True:
            await asyncio.sleep(RENEW_WALL_S)
            if self.jobs:
                self._send(self.state())


class ComputeWatch:
    """The clock owner's side: is any service computing now? Fed states and wall time."""

    def __init__(self) -> None:
        self._until: dict[str, float] = {}  # service: wall s its computing state holds until

    def on_state(self, state: ComputeState, wall_s: float) -> None:
        if state.jobs:
            self._until[state.service] = wall_s + state.lease_s
        else:
            self._until.pop(state.service, None)

    def active(self, wall_s: float) -> list[str]:
        """The services computing now (their leases not run out)."""
        for name in [n for n, until in self._until.items() if until < wall_s]:
            del self._until[name]
        return sorted(self._until)
