"""What the mission core is told each moment (`Now`) and what it asks the service to do (the
actions), with the outbox its parts put actions in, in the order they decide them."""

from __future__ import annotations

from dataclasses import dataclass

from schemas.detection import DetectRequest, RelocateRequest
from schemas.frontseat import FrontseatCommand, FrontseatStatus
from schemas.mission import MissionCheckpoint
from schemas.nav import DriftEstimate, NavState
from schemas.planning import FollowPath, PlanRequest


@dataclass(frozen=True)
class Now:
    """The moment of an input: mission time, what computing costs the mission (mission s per
    wall s while a plan or a detection runs: the clock's compute speed), the newest
    navigation and frontseat status heard, and a wall reading (s)."""

    t_s: float
    compute_speed: float = 1.0
    nav: NavState | None = None
    frontseat: FrontseatStatus | None = None
    wall_s: float = 0.0


@dataclass(frozen=True)
class SendPath:
    message: FollowPath


@dataclass(frozen=True)
class SendCommand:
    message: FrontseatCommand


@dataclass(frozen=True)
class AskPlanner:
    request: PlanRequest


@dataclass(frozen=True)
class AskDetector:
    request: DetectRequest


@dataclass(frozen=True)
class AskRelocate:
    request: RelocateRequest


@dataclass(frozen=True)
class PublishDrift:
    message: DriftEstimate


@dataclass(frozen=True)
class SaveCheckpoint:
    state: MissionCheckpoint


Action = (SendPath | SendCommand | AskPlanner | AskDetector | AskRelocate | PublishDrift
          | SaveCheckpoint)


class Outbox:
    """The actions decided since the service last took them, in order. Every part of the
    core puts into the same one, so that a path sent by one and a query asked by another go
    out in the order they were decided."""

    def __init__(self, state: MissionCheckpoint) -> None:
        self._state = state
        self._actions: list[Action] = []

    def put(self, action: Action) -> None:
        self._actions.append(action)

    def save(self) -> None:
        """The checkpoint, as it is now, to be written."""
        self._actions.append(SaveCheckpoint(self._state))

    def take(self) -> list[Action]:
        out, self._actions = self._actions, []
        return out


class Ids:
    """Path and request ids: `label/what/seq`. After a restart the count starts again, so the
    run number keeps the new ids apart from those the follower already reported done."""

    def __init__(self, state: MissionCheckpoint) -> None:
        self._state = state
        self.seq = 0

    def next(self, label: str, what: str) -> str:
        self.seq += 1
        run = f"r{self._state.restarts}." if self._state.restarts else ""
        return f"{label}/{what}/{run}{self.seq}"
