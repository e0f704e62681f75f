"""The mission handler's settings, validated from the launch file; read by its core."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Model
from schemas.mission import MissionSpec


class HandlerParams(Model):
    mission: MissionSpec = Field(default_factory=MissionSpec)
    checkpoint: str | None = Field(None, description="progress file; resumed when present")
    mission_id: str | None = Field(
        None, description="the mission's id: a checkpoint is resumed only when it is its own")
    plan_budget_s: float = Field(1.0, gt=0, description="planner budget per query, wall s")
    plan_timeout_s: float = Field(15.0, gt=0, description="give up on a query after, wall s")
    detect_timeout_s: float = Field(
        30.0, gt=0, description="give up on detecting again after a pass, wall s; the mission "
        "goes on with what it has")
    report_wait_s: float = Field(
        120.0, gt=0, description="mission s after the handover to wait for the survey's "
        "detection; then the mission ends, saying why")
    service_wait_s: float = Field(
        60.0, gt=0, description="mission s a query waits, with back-off, for a planner or "
        "detector that is not there (being restarted); then the subarea is skipped")
    first_plan_s: float = Field(
        3.0, gt=0, description="expected wall time from handover to the first plan: detection "
        "and one query; the first straight path is that long in mission time")
    # The planner plans inside the vehicle's limits with room for the follower's tracking.
    turn_radius_factor: float = Field(1.1, ge=1.0)
    vertical_speed_factor: float = Field(0.85, gt=0, le=1.0)
    obstacle_margin_m: float = Field(5.0, ge=0)
    relocate: bool = Field(
        True, description="when the navigation states an uncertainty: sight each target again "
        "before its pass, fly the pass where it is seen, aim what is still to fly with the "
        "drift that shows, and pass a target again whose box moved off its pass (false: every "
        "pass and lane where the survey saw it, and a target passed again only when it turns "
        "out a whole of pieces)")
    relocate_timeout_s: float = Field(
        10.0, gt=0, description="give up on finding a target again, wall s; its pass is flown "
        "where the drift estimate puts it")
