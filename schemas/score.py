"""A mission report scored against its scenario's ground truth (scoring/, issue 25): what was
found, inspected and covered where the world really is, the limits as flown and the
navigation's drift. Metres, seconds, metres per second; degrees nowhere.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import Model
from schemas.timeline import TimelineEntry

NorthEast = tuple[float, float]


class TargetScore(Model):
    """One true target (scenario.targets[index]): found, and inspected in truth."""

    index: int = Field(description="its place in scenario.targets")
    kind: Literal["box", "cylinder"]
    center_m: NorthEast = Field(description="true [north, east], m")
    height_m: float = Field(description="true height above the seabed, m")
    found: bool = Field(description="a reported target lies within match_radius_m of it")
    report_id: int | None = Field(description="the reported target matched to it")
    report_distance_m: float | None = Field(
        description="from the matched report's centre (navigation frame) to the true centre, m")
    match_radius_m: float | None = Field(
        description="the matched report's allowance: the target's size (half its longer side, "
        "or its radius) plus the navigation error at the report's found_t, m")
    nav_error_at_found_m: float | None = Field(
        description="|navigation - truth| horizontal at the matched report's found_t, m")
    clearance_depth_m: float = Field(
        description="true top depth (the world's depth below the centre) minus "
        "inspection.target_clearance, m")
    inspected: bool = Field(
        description="the true track came within the inspection radius horizontally of the true "
        "centre while within the depth band of clearance_depth_m")
    pass_distance_m: float | None = Field(
        description="closest horizontal approach of the true track to the true centre among "
        "its points within the depth band; None: the track never was in the band")
    pass_depth_error_m: float | None = Field(
        description="depth of the track at that closest approach minus clearance_depth_m, m "
        "(positive: deeper, nearer the target)")
    pass_t_s: float | None = Field(description="mission time of that closest approach, s")


class HeightRecall(Model):
    """Recall among the true targets of one height band [min_height_m, max_height_m)."""

    min_height_m: float
    max_height_m: float | None = Field(description="None: no upper bound")
    targets: int
    found: int
    recall: float | None = Field(description="found / targets; None without targets")


class FalseDetection(Model):
    """A reported target that matched no true target. A second report of a true target
    already matched to another report counts here too (duplicate_of says which)."""

    report_id: int
    center: NorthEast = Field(description="[north, east] as reported (navigation frame), m")
    nearest_true_m: float | None = Field(
        description="to the nearest true target's centre, m; None: there is none")
    duplicate_of: int | None = Field(
        description="index of the true target it would match, had another report not been "
        "matched to it first; None: it is near no true target")


class CoverageScore(Model):
    """Coverage of the survey area by soundings cast from the true track."""

    truth_pct: float = Field(ge=0, le=100, description="cells of the survey area with at least "
                             "min_soundings soundings from the true poses, %")
    reported_final_pct: float = Field(ge=0, le=100,
                                      description="what the report says (report.coverage)")
    cells: int = Field(description="gap_cell squares whose centres lie inside the area")
    covered_cells: int
    pings_cast: int = Field(description="pings cast from the true track")
    pings: int = Field(description="pings the payload would have made, sonar on")
    beams_cast: int = Field(description="beams cast per ping (a subset of the sonar's: seabed "
                            "neighbours at most sample_spacing_m apart)")
    sample_spacing_m: float = Field(description="the most cast soundings are apart on a flat "
                                    "seabed, across and along track, m")


class LimitScore(Model):
    """One limit of scenario.vehicle against report.limits."""

    name: Literal["max_vertical_speed", "min_altitude", "max_depth"]
    limit: float = Field(description="m/s or m, the scenario's")
    flown: float | None = Field(description="m/s or m, the report's; None: not recorded")
    tolerance: float = Field(description="m/s or m allowed beyond the limit")
    kept: bool = Field(description="within limit and tolerance (a limit not recorded is kept)")


class DriftScore(Model):
    """The navigation's horizontal error against the truth, over the report's rows."""

    max_m: float = Field(description="largest |navigation - truth|, m")
    final_m: float = Field(description="|navigation - truth| at the last row, m")
    distance_m: float = Field(description="horizontal length of the true track, m")
    final_pct_of_distance: float | None = Field(
        description="final_m as a % of distance_m; None when the track has no length")


class Score(Model):
    scenario: str
    result: str = Field(description="the report's result")
    trajectory_source: Literal["truth", "estimate"] = Field(
        description="estimate: the report's trajectory is the frontseat's own estimate, so this "
        "score is in that estimate, not in truth")
    passed: bool
    reasons: list[str] = Field(description="why it did not pass; empty when it passed")
    targets: list[TargetScore]
    recall: float | None = Field(description="found / true targets; None without targets")
    recall_by_height: list[HeightRecall]
    false_detections: list[FalseDetection]
    inspected: int = Field(description="true targets inspected in truth")
    coverage: CoverageScore
    limits: list[LimitScore]
    loiters: list[TimelineEntry] = Field(description="the timeline's LOITER entries")
    drift: DriftScore | None = Field(description="None: the report has no navigation rows")
