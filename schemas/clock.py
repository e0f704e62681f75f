"""The mission clock as it travels on the bus."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Message


class ClockTick(Message):
    """Mission time, published by whoever owns the clock (the frontseat)."""

    t_s: float = Field(ge=0, description="mission time, s")
    speed: float = Field(gt=0, description="mission seconds per wall second (1 is real time)")
    seq: int = Field(ge=0, description="tick counter, to spot a restarted clock")
    paused: bool = Field(False, description="time stands at t_s (the mission has not started)")
    compute_speed: float | None = Field(
        None, gt=0, description="mission seconds per wall second while a service computes "
        "(planning, detection); None: the same as speed")
