"""Plan requests and replies, and the paths the follower flies."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from schemas.arrays import Array
from schemas.base import Message, Model
from schemas.bathymetry import BathymetryModel


class Pose(Model):
    """A position and heading in north-east-depth."""

    north_m: float
    east_m: float
    depth_m: float
    heading_rad: float = Field(description="clockwise from north")


class VehicleLimits(Model):
    """What the vehicle can fly; the planner must keep every one of them."""

    speed_mps: float = Field(gt=0)
    min_turn_radius_m: float = Field(gt=0)
    max_vertical_speed_mps: float = Field(gt=0)
    min_altitude_m: float = Field(ge=0)
    max_depth_m: float = Field(gt=0)

    @model_validator(mode="after")
    def _climb_possible(self) -> VehicleLimits:
        if self.max_vertical_speed_mps >= self.speed_mps:
            raise ValueError("max_vertical_speed_mps must be below speed_mps")
        return self


class Obstacle(Model):
    """A box standing in the water (a target), with yaw; the planner keeps out of it."""

    center_m: tuple[float, float] = Field(description="[north, east], m")
    size_m: tuple[float, float] = Field(description="[length, width], m")
    yaw_rad: float
    top_depth_m: float = Field(description="shallowest point of the box, m")
    bottom_depth_m: float = Field(description="deepest point of the box (its foot), m")


class PlanRequest(Message):
    """A start-to-goal query to the planner."""

    request_id: str = Field(min_length=1, max_length=128)
    start: Pose
    goal: Pose
    limits: VehicleLimits
    budget_s: float = Field(gt=0, le=600, description="planning time budget, wall s")
    seed: int = Field(default=0, ge=0)
    bathymetry: BathymetryModel | None = None
    obstacles: list[Obstacle] = Field(default_factory=list)
    area_m: list[tuple[float, float]] | None = Field(
        default=None, description="optional polygon [[north, east], ...] the path stays in"
    )


class Route(Model):
    """A path to fly: points in north-east-depth, no more than about 1 m apart."""

    path_id: str = Field(min_length=1, max_length=128)
    points: Array("<f8", None, 3) = Field(  # type: ignore[valid-type]
        description="(M, 3) [north, east, depth], m"
    )
    speed_mps: float = Field(gt=0, description="surge speed along it, m/s")

    @model_validator(mode="after")
    def _two_points(self) -> Route:
        if self.points.shape[0] < 2:
            raise ValueError("a path needs at least two points")
        return self

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


class PlanReply(Message):
    """The planner's answer: a flyable path, and how it was made."""

    request_id: str
    path: Route
    stage: Literal["rrt_star", "smoothed"]
    planning_s: float = Field(ge=0, description="wall time spent, s")
    length_m: float = Field(ge=0)
    note: str = Field(default="", max_length=500, description="e.g. why smoothing was not used")


class FollowPath(Message):
    """Mission handler to path follower: fly this path, now or after the current one."""

    t_s: float = Field(ge=0)
    path: Route
    mode: Literal["replace", "append"] = "append"
    label: str = Field(default="", max_length=128, description="e.g. inspect:0, fill:2")
    kind: Literal["hold", "transit", "inspect", "fill", "sight"] = Field(
        default="transit", description="hold: straight on while a plan is being made; sight: "
        "beside a target, so the swath sees it again before its pass"
    )
    ref_id: int | None = Field(default=None, description="the target's or gap's id")
    planning_s: float = Field(default=0.0, ge=0, description="wall time the plan took, s")


class PathProgress(Message):
    """The path follower's progress along what it flies."""

    t_s: float = Field(ge=0)
    path_id: str | None = Field(description="the path being flown; None when idle")
    along_m: float = Field(ge=0, description="distance flown along the path, m")
    length_m: float = Field(ge=0)
    cross_track_m: float = Field(description="signed distance from the path, m; + to starboard")
    queued: int = Field(ge=0, description="paths waiting after this one")
    done: list[str] = Field(default_factory=list, description="ids of paths finished so far")
    holding: bool = Field(
        default=False, description="nothing to fly while in control: the follower circles")
    epoch: str = Field(default="", max_length=64, description="the follower process's own "
                       "id: a new one is a restarted follower, which has lost its queue")
