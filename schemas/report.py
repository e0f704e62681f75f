"""The mission report (design 4.3), written by `auv run --report`.

Field names are a public contract. Units: metres, seconds, degrees (as in every file).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import Model
from schemas.detection import CoverageGap
from schemas.timeline import TimelineEntry

NorthEast = tuple[float, float]


class Handover(Model):
    survey_end_t: float | None = Field(description="mission time the survey ended, s")
    first_setpoint_t: float | None = Field(description="mission time of the first setpoint, s")
    deadline: float = Field(description="the handover deadline, s after survey end")
    met: bool


class ReportRelocation(Model):
    """Before an inspection pass, where the swath saw the target again."""

    t: float = Field(description="mission time it was looked for, s")
    seen: bool = Field(description="false: not seen again where it should be; the pass was "
                       "flown where the drift estimate put it")
    shift: NorthEast | None = Field(description="[north, east] m from where the survey found "
                                    "it to where it was seen again (the navigation's drift)")
    pass_center: NorthEast = Field(description="[north, east] the pass was flown over, m")
    reason: str = ""


class ReportTarget(Model):
    id: int
    center: NorthEast
    size: tuple[float, float, float] = Field(description="[length, width, height], m")
    yaw: float = Field(description="degrees")
    top_depth: float
    points: int
    found_t: float | None = Field(default=None, description="s, mission time it was first found")
    found_in: Literal["survey", "fill", "inspection"] | None = None
    relocation: ReportRelocation | None = Field(
        default=None, description="the target looked for again before its pass (only when the "
        "navigation states an uncertainty); None: its pass was flown where it was found")


class ReportGap(Model):
    id: int
    polygon: list[NorthEast]
    area: float = Field(description="m^2")

    @classmethod
    def of(cls, gap: CoverageGap) -> ReportGap:
        return cls(id=gap.id, polygon=gap.polygon_m, area=gap.area_m2)


class PlanEntry(Model):
    kind: Literal["transit", "inspect", "fill"]
    target_or_gap_id: int | None
    purpose: Literal["sight"] | None = Field(
        None, description="sight: a transit beside the target, flown so the swath sees it again "
        "before its pass (an addition to design 4.3)")
    planning_s: float
    length_m: float
    path: list[tuple[float, float, float]] = Field(description="[[n, e, depth], ...]")


class Coverage(Model):
    survey_pct: float = Field(ge=0, le=100)
    final_pct: float = Field(ge=0, le=100)


class FlownLimits(Model):
    """The extremes actually flown."""

    max_vertical_speed: float = Field(description="m/s, largest |d(depth)/dt| flown")
    min_altitude: float | None = Field(description="m, lowest altitude flown")
    max_depth: float = Field(description="m, deepest point flown")


class NavigationRecord(Model):
    """A frontseat's navigation file: where the vehicle believed it was, at its trajectory
    file's times, and what that trajectory is (the frontseat alone knows whether it has the
    truth)."""

    trajectory_source: Literal["truth", "estimate"]
    rows: list[tuple[float, float, float]] = Field(description="[[t, north, east], ...]")


class Timings(Model):
    detect_s: float | None
    first_plan_s: float | None
    total_plan_s: float | None
    wall_s: float
    speed: float = Field(description="the most the clock might run (10000: `--speed max`)")
    real_time_factor: float | None = Field(
        None, description="mission s per wall s achieved, from the dive to the surface")
    lockstep_waits: int = Field(0, ge=0, description="steps held for the backseat's answer")
    lockstep_wait_s: float = Field(0.0, ge=0, description="wall time so held, s")
    lockstep_lapses: int = Field(0, ge=0, description="graces missed: time went on")
    survey_to_report_s: float | None = Field(
        None, description="wall s from the survey-done event to the survey's detection report, "
        "both as heard on the bus")


class Following(Model):
    """How closely the follower kept to its paths (an addition to design 4.3), measured in the
    vehicle's own navigation frame, where its paths are: sideways of the path, whatever way
    the vehicle points (in a current it crabs)."""

    cross_track_rms_m: float
    cross_track_max_m: float
    samples: int


class Drift(Model):
    """The backseat's estimate of its navigation's drift since the survey, at the mission's end
    (an addition to design 4.3)."""

    shift: NorthEast = Field(description="[north, east] m")
    sigma: float = Field(description="1-sigma of each component, m")
    updates: int = Field(description="targets seen again that went into it")


class ServiceRestart(Model):
    """A service that died during the mission: started again by the launcher, or (the reason
    says "not restarted") left stopped."""

    service: str
    t: float | None = Field(description="mission time it was seen dead, s")
    reason: str = Field(description="how it died: its exit status or signal")


class MissionReport(Model):
    scenario: str
    result: Literal["completed", "partial", "loiter_timeout", "aborted", "failed"] = Field(
        description="completed: every subarea flown; partial: some skipped (see reason); "
        "failed: the vehicle's own process died")
    reason: str
    mission_id: str | None = Field(None, description="this run's id: its files are in run_dir")
    run_dir: str | None = Field(None, description="where this run's logs and records are")
    handover: Handover
    targets: list[ReportTarget]
    gaps: list[ReportGap]
    plan: list[PlanEntry]
    trajectory: list[tuple[float, float, float, float, float | None, float]] = Field(
        description="[[t, north, east, depth, altitude, heading_deg], ...], at least 1 Hz"
    )
    navigation: list[tuple[float, float, float]] = Field(
        default_factory=list, description="[[t, north, east], ...] at the trajectory's times: "
        "where the vehicle believed it was")
    trajectory_source: Literal["truth", "estimate"] = Field(
        "truth", description="truth: the simulator's own; estimate: a frontseat that knows no "
        "truth (DUNE), whose trajectory is its navigation")
    coverage: Coverage
    limits: FlownLimits | None = Field(
        description="from the frontseat's own record; None when it left none")
    timings: Timings
    restarts: list[ServiceRestart] = Field(default_factory=list)
    timeline: list[TimelineEntry]
    following: Following | None = None
    drift: Drift | None = None
