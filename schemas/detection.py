"""What the detector found in the survey's soundings: targets and coverage gaps."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import Message, Model

NorthEast = tuple[float, float]


class DetectedTarget(Model):
    """An object standing above the seabed, with its oriented bounding box."""

    id: int = Field(ge=0)
    center_m: NorthEast = Field(description="[north, east] of the box centre, m")
    size_m: tuple[float, float, float] = Field(
        description="[length, width, height] m; length along yaw, height above the local seabed"
    )
    yaw_rad: float = Field(description="heading of the box's long axis, clockwise from north")
    top_depth_m: float = Field(description="depth of its shallowest sounding, m")
    points: int = Field(ge=1, description="soundings in its cluster")
    found_t_s: float = Field(0.0, ge=0, description="mission time of the report it first came in")
    found_in: Literal["survey", "fill", "inspection"] = Field(
        "survey", description="what the vehicle was flying when its soundings came in")


class CoverageGap(Model):
    """A connected region of the survey area with too few soundings."""

    id: int = Field(ge=0)
    polygon_m: list[NorthEast] = Field(min_length=3, description="[[north, east], ...], m")
    area_m2: float = Field(gt=0)
    cells: int = Field(ge=1, description="gap-grid cells it covers")


class DetectionReport(Message):
    """The detector's findings: at the end of the survey, and again after the backseat's
    passes. Targets keep their ids from one report to the next."""

    t_s: float = Field(ge=0, description="mission time of the report, s")
    seq: int = Field(0, ge=0, description="report number: 0 at the survey's end, then 1, 2...")
    during: Literal["survey", "fill", "inspection"] = Field(
        "survey", description="what the soundings new in this report were flown for")
    new_ids: list[int] = Field(default_factory=list, description="targets no earlier report had")
    merged: dict[int, int] = Field(
        default_factory=dict, description="ids of earlier reports that turned out to be pieces "
        "of another target: each retired id -> the id of the target it is part of")
    soundings: int = Field(ge=0, description="soundings the detection used")
    cell_m: float = Field(gt=0)
    targets: list[DetectedTarget] = Field(default_factory=list)
    gaps: list[CoverageGap] = Field(default_factory=list)
    detect_s: float = Field(ge=0, description="compute time of the detection, wall s")


class DetectRequest(Message):
    """Mission handler to detector: detect again over every sounding so far, now that a
    subarea has been flown."""

    t_s: float = Field(ge=0, description="mission time when asked, s")
    during: Literal["fill", "inspection"] = Field(
        description="what the soundings since the last report were flown for")
    label: str = Field(default="", max_length=128, description="the subarea just flown")
    drift_shift_m: NorthEast | None = Field(
        None, description="the navigation's drift since the survey, as the backseat estimates "
        "it: the new soundings are filed back into the survey's frame by taking it off; None: "
        "filed as they came")


class RelocateRequest(Message):
    """Mission handler to detector: find this target again in the soundings since `since_t_s`
    (the approach to its pass), in the navigation frame of now."""

    t_s: float = Field(ge=0, description="mission time when asked, s")
    target_id: int = Field(ge=0)
    expected_m: NorthEast = Field(description="[north, east] where it should be now, m")
    search_radius_m: float = Field(gt=0, description="look this far from expected_m, m")
    size_m: tuple[float, float, float] = Field(description="[length, width, height] as found")
    yaw_rad: float
    since_t_s: float = Field(ge=0, description="only soundings from pings after this, s")


class Relocation(Message):
    """Where the detector saw a target again (design: the navigation frame of the pings)."""

    t_s: float = Field(ge=0, description="mission time of the newest ping used, s")
    target_id: int = Field(ge=0)
    seen: bool
    center_m: NorthEast | None = Field(None, description="[north, east] of the box seen, m")
    top_depth_m: float | None = None
    size_m: tuple[float, float, float] | None = Field(
        None, description="[length, width, height] of the box seen, m")
    points: int = Field(0, ge=0, description="soundings of the target seen again")
    reason: str = Field("", max_length=300, description="why not seen, when not")
