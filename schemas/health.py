"""A service's health record, published periodically by the runtime."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import Message, Model

ServiceState = Literal["starting", "running", "stopping", "stopped", "failed"]


class TopicCounters(Model):
    """Traffic on one key expression, as one service saw it."""

    key: str
    direction: Literal["in", "out", "query", "serve"]
    messages: int = Field(ge=0, description="accepted (in) or sent (out)")
    rejected: dict[str, int] = Field(default_factory=dict, description="by reason")
    dropped: int = Field(default=0, ge=0, description="superseded before use (latest-only)")


class Health(Message):
    """How a service is doing."""

    service: str
    state: ServiceState
    pid: int = Field(ge=0)
    host: str = ""
    uptime_s: float = Field(ge=0, description="wall s since the process started")
    t_s: float | None = Field(default=None, description="mission time; None before the clock")
    topics: list[TopicCounters] = Field(default_factory=list)
    detail: str = Field(default="", max_length=500)
