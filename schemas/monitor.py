"""What `auv monitor --once --json` prints: one snapshot of a vehicle, for scripts."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Model
from schemas.frontseat import Mode
from schemas.mission import Phase


class NavView(Model):
    t_s: float
    north_m: float
    east_m: float
    depth_m: float
    altitude_m: float | None
    heading_deg: float = Field(ge=0, lt=360)
    surge_mps: float


class MissionView(Model):
    phase: Phase
    subareas_done: int
    subareas_total: int
    subareas_skipped: int
    current: str | None = Field(description="the subarea being flown")
    planning: str | None = Field(description="the subarea being planned, ahead of it")
    detail: str


class TargetView(Model):
    id: int
    center_m: tuple[float, float]
    size_m: tuple[float, float, float]
    yaw_deg: float
    top_depth_m: float


class GapView(Model):
    id: int
    area_m2: float
    cells: int


class ServiceView(Model):
    name: str
    alive: bool = Field(description="holds its liveliness token now")
    state: str | None = Field(description="from its last health record")
    pid: int | None = None
    uptime_s: float | None = None
    rates_hz: dict[str, float] = Field(default_factory=dict,
                                       description="messages per wall second, by key")
    rejected: dict[str, int] = Field(default_factory=dict, description="total, by key")
    detail: str = ""


class EventView(Model):
    t_s: float = Field(description="mission time, s")
    kind: str
    mode: Mode = Field(description="the mode after the event")
    reason: str = ""


class LogView(Model):
    service: str
    level: str
    event: str
    t_s: float | None
    wall: str
    fields: dict[str, object] = Field(default_factory=dict)


class MonitorSnapshot(Model):
    vehicle: str
    endpoint: str
    wall: str = Field(description="ISO 8601 UTC, when the snapshot was taken")
    mode: Mode | None = None
    mode_since_s: float | None = None
    t_s: float | None = Field(None, description="mission time, from the frontseat")
    real_time_factor: float | None = Field(None, description="mission s per wall s, so far")
    lockstep_waits: int = Field(0, description="steps the frontseat held for the backseat")
    lockstep_wait_s: float = Field(0.0, description="wall time so held, s")
    lockstep_lapses: int = Field(0, description="times the backseat missed the grace")
    computing: bool = Field(False, description="a service computes: time runs at real time")
    nav: NavView | None = None
    mission: MissionView | None = None
    targets: list[TargetView] = Field(default_factory=list)
    gaps: list[GapView] = Field(default_factory=list)
    services: list[ServiceView] = Field(default_factory=list)
    events: list[EventView] = Field(default_factory=list,
                                    description="the frontseat's latest events, the newest last")
    logs: list[LogView] = Field(default_factory=list, description="the newest last")
