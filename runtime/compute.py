"""A service telling the vehicle that it is computing (planning, detecting).

A simulated clock owner listens, and runs mission time at the speed the vehicle's own computer
would take while any computation is under way: on a fast-forward simulation one second of
planning then costs the mission what it costs in the water. The state is sent on every change
and renewed while work goes on, so a service that dies mid-computation lets time run on.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from schemas.compute import ComputeState

RENEW_WALL_S = 0.5
LEASE_WALL_S = 2.0  # four renewals may be missed before the state lapses


class ComputeTracker:
    def __init__(self, service: str, send: Callable[[ComputeState], None]) -> None:
        self._service = service
        self._send = send
        self._jobs: dict[str, int] = {}

    @property
    def jobs(self) -> int:
        return sum(self._jobs.values())

    def state(self) -> ComputeState:
        what = ",".join(sorted(k for k, n in self._jobs.items() if n))
        return ComputeState(service=self._service, jobs=self.jobs, what=what[:64],
                            lease_s=LEASE_WALL_S)

    @contextmanager
    def __call__(self, what: str) -> Iterator[None]:
        self._jobs[what] = self._jobs.get(what, 0) + 1
        self._send(self.state())
        try:
            yield
        finally:
            self._jobs[what] -= 1
            self._send(self.state())

    def hold(self, what: str, busy: bool) -> None:
        """For work that is not one block of code: say `what` is (or is no longer) under way;
        said only when it changes."""
        if bool(self._jobs.get(what)) == busy:
            return
        self._jobs[what] = 1 if busy else 0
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
