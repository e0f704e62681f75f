"""How a topic is declared: its key pattern, message type and delivery policy.

A topic's policy decides what a slow subscriber loses: LATEST keeps only the newest sample
per key (state streams), LOSSLESS keeps all of them in order and pushes back on the network
when full (commands, reports, data). A retained topic keeps its last samples at the
publisher, so a subscriber that joins late still gets the current state.
"""

from __future__ import annotations

import string
from dataclasses import dataclass
from enum import StrEnum
from typing import Generic, TypeVar

from schemas.base import Message

M = TypeVar("M", bound=Message)
Req = TypeVar("Req", bound=Message)
Rep = TypeVar("Rep", bound=Message)


class Policy(StrEnum):
    LATEST = "latest"
    LOSSLESS = "lossless"


def _fields(pattern: str) -> list[str]:
    return [f for _, f, _, _ in string.Formatter().parse(pattern) if f]


@dataclass(frozen=True)
class _Keyed:
    name: str
    pattern: str
    doc: str

    def key(self, vehicle: str, **parts: str) -> str:
        """The concrete key expression, e.g. key("auv1") -> "auv/auv1/nav"."""
        return self.pattern.format(vehicle=vehicle, **parts)

    def wildcard(self, vehicle: str) -> str:
        """The key expression that matches every instance: free parts become `*`."""
        return self.pattern.format(vehicle=vehicle, **{f: "*" for f in self.parts})

    @property
    def parts(self) -> list[str]:
        return [f for f in _fields(self.pattern) if f != "vehicle"]


@dataclass(frozen=True)
class Topic(_Keyed, Generic[M]):
    """A stream of messages of one type."""

    type: type[M]
    policy: Policy
    capacity: int
    retained: int = 0  # samples per key kept for late subscribers; 0: none

    def __post_init__(self) -> None:
        if self.policy is Policy.LATEST and self.capacity < 1:
            raise ValueError(f"{self.name}: a latest-only topic keeps at least one key")


@dataclass(frozen=True)
class QueryTopic(_Keyed, Generic[Req, Rep]):
    """A request/reply service: one request type, one reply type, QueryError on failure."""

    request: type[Req]
    reply: type[Rep]
    capacity: int = 64  # queries waiting to be handled
