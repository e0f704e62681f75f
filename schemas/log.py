"""A log record as it travels on the bus, for remote monitors."""

from __future__ import annotations

from typing import Any

from pydantic import Field

from schemas.base import Message


class LogRecord(Message):
    """One structlog event: its name, level and key-value fields."""

    service: str
    vehicle: str
    level: str
    event: str
    wall: str = Field(description="ISO 8601 UTC time it was logged")
    t_s: float | None = Field(default=None, description="mission time; None before the clock")
    fields: dict[str, Any] = Field(default_factory=dict)
