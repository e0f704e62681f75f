"""The mission handler's progress."""

from __future__ import annotations

from enum import StrEnum

from pydantic import Field

from schemas.base import Message


class Phase(StrEnum):
    WAITING = "waiting"  # the survey is still on
    HANDOVER = "handover"  # holding control with the straight-line path
    PLANNING = "planning"
    INSPECTING = "inspecting"
    FILLING = "filling"
    RETURNING = "returning"
    DONE = "done"


class MissionStatus(Message):
    """Where the backseat's mission extension is."""

    t_s: float = Field(ge=0)
    phase: Phase
    subareas_total: int = Field(ge=0)
    subareas_done: int = Field(ge=0)
    subareas_skipped: int = Field(default=0, ge=0)
    current: str | None = Field(default=None, description="label of the subarea being flown")
    detail: str = Field(default="", max_length=500)
