"""A campaign (`auv campaign`, design 4.1): many missions, each an isolated `auv run` flown as
a Dask task, each scored in truth; what one mission's task hands back, and the row it makes in
`campaign.csv`. Seconds and metres; degrees nowhere.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import Model
from schemas.scenario import Scenario
from schemas.score import Score

# What a row's result may be: a report's own, or what stopped the mission from giving one.
RowResult = Literal["completed", "partial", "loiter_timeout", "aborted", "failed",
                    "invalid", "timeout", "no_report", "lost", "stopped"]


class CampaignMission(Model):
    """One mission to fly: a scenario, named (its folder in the campaign's DIR)."""

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
    source: str = Field(description="the scenario file it came from, or random:SEED")
    seed: int | None = Field(None, description="the random world's seed; None: from a file")
    scenario: Scenario | None = Field(
        description="None: the file did not validate (error says why)")
    error: str = Field("", description="why the scenario cannot be flown, one line")
    launch: str | None = Field(
        None, description="its own launch file (NAME.launch.yaml beside its scenario); None: "
        "the campaign's")


class MissionOutcome(Model):
    """What a mission's task hands back: its row's figures, its score, and its files (all of
    them or none: the campaign writes them)."""

    name: str
    result: RowResult
    reason: str = ""
    worker: str = Field("", description="the Dask worker that flew it")
    wall_s: float = Field(0.0, ge=0, description="the mission's own wall time, s")
    mission_s: float | None = Field(None, description="mission time flown, s")
    score: Score | None = None
    plan_worst_s: float | None = Field(
        None, description="the slowest plan reply, s of wall time from its asking")
    files: dict[str, bytes] = Field(
        default_factory=dict, description="relative path in the mission's folder: content "
        "(the report, its map, the logs, what `auv run` printed)")


class CampaignRow(Model):
    """One mission's line in campaign.csv (design 4.1's columns, then issue 26's)."""

    name: str
    seed: int | None
    result: RowResult
    reason: str
    targets_true: int | None
    targets_found: int | None
    targets_inspected: int | None
    false_detections: int | None
    coverage_pct: float | None = Field(description="in truth, %")
    loiter_entries: int | None
    wall_s: float
    real_time_factor: float | None = Field(description="mission s per wall s")
    worker: str
    passed: bool = Field(description="completed and scored clean in truth")
    attempts: int = Field(1, ge=1, description="2: its first worker was lost, flown again")
    plan_worst_s: float | None = Field(description="the slowest plan reply, s")
    drift_max_m: float | None = Field(description="largest |navigation - truth|, m")
    drift_final_pct: float | None = Field(description="final drift, % of the distance run")
