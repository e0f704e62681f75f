"""What the detector found in the survey's soundings: targets and coverage gaps."""

from __future__ import annotations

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


class CoverageGap(Model):
    """A connected region of the survey area with too few soundings."""

    id: int = Field(ge=0)
    polygon_m: list[NorthEast] = Field(min_length=3, description="[[north, east], ...], m")
    area_m2: float = Field(gt=0)
    cells: int = Field(ge=1, description="gap-grid cells it covers")


class DetectionReport(Message):
    """The detector's findings at the end of the survey."""

    t_s: float = Field(ge=0, description="mission time of the report, s")
    soundings: int = Field(ge=0, description="soundings the detection used")
    cell_m: float = Field(gt=0)
    targets: list[DetectedTarget] = Field(default_factory=list)
    gaps: list[CoverageGap] = Field(default_factory=list)
    detect_s: float = Field(ge=0, description="compute time of the detection, wall s")
