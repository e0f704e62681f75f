"""The frontseat's modes, its status and events, and what the backseat may ask of it."""

from __future__ import annotations

from enum import StrEnum
from typing import Literal

from pydantic import Field

from schemas.base import Message, Model


class Mode(StrEnum):
    """The frontseat's modes (design 4.4)."""

    DIVE = "DIVE"
    SURVEY = "SURVEY"
    HANDOVER = "HANDOVER"
    BACKSEAT = "BACKSEAT"
    LOITER = "LOITER"
    SURFACE = "SURFACE"
    ENDED = "ENDED"


# The modes in which the backseat steers (HANDOVER: it is due to, with its first setpoint).
BACKSEAT_STEERS = frozenset({Mode.HANDOVER, Mode.BACKSEAT})


class FrontseatStatus(Message):
    """The frontseat's state, published periodically and on every change."""

    t_s: float = Field(ge=0, description="mission time, s")
    mode: Mode
    mode_since_s: float = Field(ge=0, description="mission time the mode was entered, s")
    handover_deadline_s: float | None = Field(
        default=None, description="in HANDOVER: mission time by which a setpoint must arrive, s"
    )
    mission_timeout_s: float = Field(gt=0, description="mission time at which it surfaces, s")
    setpoints_accepted: int = Field(default=0, ge=0)
    setpoints_rejected: int = Field(default=0, ge=0, description="invalid: refused")
    setpoints_clamped: int = Field(default=0, ge=0, description="beyond the envelope: clamped")
    lockstep_waits: int = Field(
        default=0, ge=0, description="steps a simulated frontseat held for the backseat's answer")
    lockstep_wait_s: float = Field(default=0.0, ge=0, description="wall time so held, s")
    lockstep_lapses: int = Field(
        default=0, ge=0, description="times the backseat missed the grace and time went on")
    real_time_factor: float | None = Field(
        default=None, ge=0, description="a simulated frontseat: mission s per wall s achieved "
        "since the dive")
    computing: bool = Field(
        default=False, description="a simulated frontseat: the backseat computes, so mission "
        "time runs at the compute speed")
    control_requested: bool = Field(
        default=False, description="in LOITER: the backseat asked for control, which its next "
        "valid setpoint takes")


EventKind = Literal[
    "mode_change",
    "survey_done",
    "handover",
    "deadline_missed",
    "setpoint_timeout",
    "control_requested",
    "control_granted",
    "control_refused",
    "mission_timeout",
    "mission_done",
]


class FrontseatEvent(Message):
    """Something the frontseat did or decided; never dropped on the bus."""

    t_s: float = Field(ge=0, description="mission time, s")
    kind: EventKind
    mode: Mode = Field(description="the mode after the event")
    previous_mode: Mode | None = None
    reason: str = Field(default="", max_length=500)
    deadline_s: float | None = Field(
        default=None, description="handover: mission time by which a setpoint must arrive, s"
    )
    survey_depth_m: float | None = Field(default=None, description="handover: the survey's depth")
    survey_speed_mps: float | None = Field(default=None, description="handover: survey speed")
    north_m: float | None = Field(default=None, description="handover: where the vehicle was")
    east_m: float | None = None
    heading_rad: float | None = Field(default=None, description="handover: its heading")
    pings: int | None = Field(
        default=None, ge=0, description="survey_done: multibeam pings sent so far, all of them "
        "the survey's (seq 1 to pings)")


class FrontseatCommand(Message):
    """The backseat asking the frontseat for control, or telling it the mission is done."""

    t_s: float = Field(ge=0, description="mission time when sent, s")
    kind: Literal["request_control", "mission_done"]
    reason: str = Field(default="", max_length=500)


class SurveyLane(Model):
    """One lane piece of the programmed survey, in the order flown."""

    lane: int = Field(ge=0, description="its lane number (skip_lanes counts these)")
    start_m: tuple[float, float] = Field(description="[north, east] where it begins, m")
    end_m: tuple[float, float]


class SurveyPlan(Message):
    """What the frontseat is programmed to fly before the backseat's turn: published once,
    kept for late listeners (a map, a remote operator)."""

    area_m: list[tuple[float, float]] = Field(min_length=3, description="polygon, [north, east]")
    depth_m: float = Field(gt=0)
    start_m: tuple[float, float] = Field(description="[north, east] where the vehicle dives")
    lanes: list[SurveyLane] = Field(min_length=1)
    origin_rad: tuple[float, float] | None = Field(
        default=None, description="[lat, lon] (WGS84, radians) of north = east = 0; None: "
        "the mission has no geodetic origin")
