"""The one table of key expressions, their message types and their delivery policies.

Every key lives under `auv/<vehicle>/`. A topic's policy decides what a slow subscriber
loses: LATEST keeps only the newest sample per key (state streams), LOSSLESS keeps all of
them in order and pushes back on the network when full (commands, reports, data). A retained
topic keeps its last samples at the publisher, so a subscriber that joins late still gets
the current state.
"""

from __future__ import annotations

import string
from dataclasses import dataclass
from enum import StrEnum
from typing import Generic, TypeVar

from schemas.base import Message
from schemas.bathymetry import BathymetryModel
from schemas.clock import ClockTick
from schemas.detection import DetectionReport
from schemas.frontseat import FrontseatCommand, FrontseatEvent, FrontseatStatus
from schemas.health import Health
from schemas.log import LogRecord
from schemas.mission import MissionStatus
from schemas.multibeam import MultibeamPing
from schemas.nav import NavState, Setpoint
from schemas.planning import FollowPath, PathProgress, PlanReply, PlanRequest
from schemas.query import QueryError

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


# Not retained: a cached tick is old by the time it arrives, and would skew a new follower.
CLOCK = Topic(
    "clock", "auv/{vehicle}/clock", "mission time, from the frontseat, 20 Hz wall",
    ClockTick, Policy.LATEST, capacity=1,
)
NAV = Topic(
    "nav", "auv/{vehicle}/nav", "navigation state, 10 Hz mission time",
    NavState, Policy.LATEST, capacity=1, retained=1,
)
# Commands: never dropped, so every invalid one is counted; the frontseat still flies only
# the newest. Never retained: a stale setpoint must not be replayed to a late frontseat.
SETPOINT = Topic(
    "setpoint", "auv/{vehicle}/setpoint", "backseat setpoints; each supersedes the last",
    Setpoint, Policy.LOSSLESS, capacity=256,
)
FRONTSEAT_STATUS = Topic(
    "frontseat_status", "auv/{vehicle}/frontseat/status", "mode, deadlines, setpoint counts",
    FrontseatStatus, Policy.LATEST, capacity=1, retained=1,
)
FRONTSEAT_EVENT = Topic(
    "frontseat_event", "auv/{vehicle}/frontseat/event", "mode changes, survey done, timeouts",
    FrontseatEvent, Policy.LOSSLESS, capacity=256, retained=32,
)
FRONTSEAT_COMMAND = Topic(
    "frontseat_command", "auv/{vehicle}/frontseat/command", "request control, mission done",
    FrontseatCommand, Policy.LOSSLESS, capacity=64,
)
MULTIBEAM = Topic(
    "multibeam", "auv/{vehicle}/multibeam/ping", "soundings of each ping",
    MultibeamPing, Policy.LOSSLESS, capacity=4096,
)
DETECTION = Topic(
    "detection", "auv/{vehicle}/detector/report", "targets and gaps found after the survey",
    DetectionReport, Policy.LOSSLESS, capacity=16, retained=1,
)
BATHYMETRY = Topic(
    "bathymetry", "auv/{vehicle}/detector/bathymetry", "the seabed as a grid of planes",
    BathymetryModel, Policy.LATEST, capacity=1, retained=1,
)
FOLLOW_PATH = Topic(
    "follow_path", "auv/{vehicle}/follower/path", "paths for the follower to fly",
    FollowPath, Policy.LOSSLESS, capacity=256,
)
PATH_PROGRESS = Topic(
    "path_progress", "auv/{vehicle}/follower/progress", "progress along the current path",
    PathProgress, Policy.LATEST, capacity=1, retained=1,
)
MISSION_STATUS = Topic(
    "mission_status", "auv/{vehicle}/mission/status", "phase and subareas done",
    MissionStatus, Policy.LATEST, capacity=1, retained=1,
)
HEALTH = Topic(
    "health", "auv/{vehicle}/health/{service}", "each service's health, every second",
    Health, Policy.LATEST, capacity=256, retained=1,
)
LOG = Topic(
    "log", "auv/{vehicle}/log/{service}", "each service's log records",
    LogRecord, Policy.LOSSLESS, capacity=4096, retained=8,  # a late monitor sees the latest
)

PLAN = QueryTopic(
    "plan", "auv/{vehicle}/planner/plan", "start-to-goal path planning",
    PlanRequest, PlanReply,
)

# Liveliness tokens, one per running service.
PRESENCE = "auv/{vehicle}/alive/{service}"

TOPICS: dict[str, Topic] = {
    t.name: t
    for t in (
        CLOCK, NAV, SETPOINT, FRONTSEAT_STATUS, FRONTSEAT_EVENT, FRONTSEAT_COMMAND, MULTIBEAM,
        DETECTION, BATHYMETRY, FOLLOW_PATH, PATH_PROGRESS, MISSION_STATUS, HEALTH, LOG,
    )
}
QUERIES: dict[str, QueryTopic] = {q.name: q for q in (PLAN,)}


def message_types() -> list[type[Message]]:
    """Every message type that travels on the bus, once each."""
    seen: dict[str, type[Message]] = {}
    for t in TOPICS.values():
        seen[t.type.__name__] = t.type
    for q in QUERIES.values():
        seen[q.request.__name__] = q.request
        seen[q.reply.__name__] = q.reply
    seen[QueryError.__name__] = QueryError
    return list(seen.values())
