"""The frontseat's timeline file (design 4.4): one entry per mode change."""

from __future__ import annotations

from itertools import pairwise

from pydantic import Field, RootModel, model_validator

from schemas.base import Model
from schemas.frontseat import Mode


class TimelineEntry(Model):
    t: float = Field(ge=0, description="mission time, s")
    mode: Mode
    reason: str


class Timeline(RootModel[list[TimelineEntry]]):
    """The list of mode changes, first DIVE at t = 0, in time order."""

    @model_validator(mode="after")
    def _ordered(self) -> Timeline:
        entries = self.root
        if entries and (entries[0].mode is not Mode.DIVE or entries[0].t != 0):
            raise ValueError("a timeline starts with DIVE at t = 0")
        if any(b.t < a.t for a, b in pairwise(entries)):
            raise ValueError("timeline entries are not in time order")
        return self
