"""A service saying that it is computing (a plan, a detection), so that a simulated clock can
run mission time at the speed the vehicle's own computer would take for it."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Message


class ComputeState(Message):
    """Sent when a service starts or ends a computation, and renewed while it goes on."""

    service: str = Field(max_length=64)
    jobs: int = Field(ge=0, description="computations in progress")
    what: str = Field(default="", max_length=64, description="e.g. plan, detect")
    lease_s: float = Field(gt=0, description="wall s: the state holds until then, unless renewed")
