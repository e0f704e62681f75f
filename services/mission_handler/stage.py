"""Where the mission extension is: an explicit stage, with the transitions it may make, and
the phase the handler's status shows for it."""

from __future__ import annotations

from enum import StrEnum

from schemas.mission import Phase


class Stage(StrEnum):
    WAITING = "waiting"  # the survey is on: nothing to do yet
    RESUMING = "resuming"  # restarted mid-mission: the vehicle is taken back at the first fix
    HANDOVER = "handover"  # the survey is done: the first hold path is to be sent
    DETECTING = "detecting"  # holding control while the survey's detection comes
    PLANNING = "planning"  # subareas to plan, a query at a time, or control to take back
    FLYING = "flying"  # every subarea planned: flying them, and looking at each pass flown
    DONE = "done"  # "mission done" said


TRANSITIONS: dict[Stage, frozenset[Stage]] = {
    Stage.WAITING: frozenset({Stage.HANDOVER}),
    Stage.RESUMING: frozenset({Stage.DETECTING, Stage.PLANNING}),
    Stage.HANDOVER: frozenset({Stage.DETECTING}),
    Stage.DETECTING: frozenset({Stage.PLANNING, Stage.DONE}),
    Stage.PLANNING: frozenset({Stage.FLYING}),
    # A target a pass shows, or control lost, is planned for again.
    Stage.FLYING: frozenset({Stage.PLANNING, Stage.DONE}),
    Stage.DONE: frozenset(),
}


class StageError(RuntimeError):
    pass


def check(before: Stage, after: Stage) -> None:
    if after not in TRANSITIONS[before]:
        raise StageError(f"the mission cannot go from {before} to {after}")


def phase(stage: Stage, flying_kind: str | None) -> Phase:
    """The status's phase: what the vehicle is doing (planning runs ahead of it, so once
    there are subareas it is what the vehicle flies: a pass, a lane, or a hold while it
    plans)."""
    if stage in (Stage.WAITING, Stage.RESUMING):
        return Phase.WAITING
    if stage in (Stage.HANDOVER, Stage.DETECTING):
        return Phase.HANDOVER
    if stage is Stage.DONE:
        return Phase.DONE
    if flying_kind is None:
        return Phase.PLANNING
    return Phase.INSPECTING if flying_kind in ("inspect", "sight") else Phase.FILLING
