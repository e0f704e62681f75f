"""What a planning query is: vehicle limits, the two end states, the time budget, and the one
error the planner raises. Small frozen dataclasses; radians and metres throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Reasons a query fails, as `PlanError.reason`.
INVALID_REQUEST = "invalid_request"
START_INVALID = "start_invalid"
GOAL_INVALID = "goal_invalid"
NO_PATH = "no_path"


class PlanError(Exception):
    """A query the planner cannot answer; `reason` is one of the codes above."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason
        self.message = message

    def __reduce__(self):  # picklable, so it can cross a process pool
        return (PlanError, (self.reason, self.message))


@dataclass(frozen=True)
class MotionLimits:
    """What the vehicle can fly and where it may go."""

    speed_mps: float
    min_turn_radius_m: float
    max_vertical_speed_mps: float
    min_altitude_m: float = 0.0
    max_depth_m: float = math.inf
    min_depth_m: float = 0.0

    def __post_init__(self) -> None:
        values = (self.speed_mps, self.min_turn_radius_m, self.max_vertical_speed_mps,
                  self.min_altitude_m, self.max_depth_m, self.min_depth_m)
        if any(math.isnan(v) for v in values):
            raise PlanError(INVALID_REQUEST, "a vehicle limit is NaN")
        if not (0 < self.speed_mps < math.inf and 0 < self.min_turn_radius_m < math.inf):
            raise PlanError(INVALID_REQUEST, "speed and min_turn_radius must be positive")
        if not 0 < self.max_vertical_speed_mps < self.speed_mps:
            raise PlanError(INVALID_REQUEST, "max_vertical_speed must be in (0, speed)")
        if self.min_altitude_m < 0 or self.min_depth_m < 0:
            raise PlanError(INVALID_REQUEST, "min_altitude and min_depth must be >= 0")
        if self.max_depth_m <= self.min_depth_m:
            raise PlanError(INVALID_REQUEST, "max_depth must be deeper than min_depth")

    @property
    def gamma_max_rad(self) -> float:
        """Steepest flight-path angle: the vertical speed limit at the surge speed."""
        return math.asin(self.max_vertical_speed_mps / self.speed_mps)

    @property
    def max_slope(self) -> float:
        """Largest |d depth / ds| along the path."""
        return self.max_vertical_speed_mps / self.speed_mps


@dataclass(frozen=True)
class Budget:
    """How long the sampling-based search may run (wall s), and its random seed."""

    time_s: float
    seed: int = 0

    def __post_init__(self) -> None:
        if not 0 < self.time_s < math.inf:
            raise PlanError(INVALID_REQUEST, "budget_s must be positive and finite")


def state(values, name: str) -> np.ndarray:
    """A (north, east, depth, heading rad) state from four finite numbers."""
    try:
        arr = np.array(values, dtype=float).reshape(-1)  # a copy: never alter the caller's
    except (TypeError, ValueError) as exc:
        raise PlanError(INVALID_REQUEST, f"{name} must be four numbers") from exc
    if arr.shape != (4,) or not np.all(np.isfinite(arr)):
        raise PlanError(INVALID_REQUEST, f"{name} must be four finite numbers")
    return arr


@dataclass(frozen=True)
class Query:
    """A start-to-goal query: states are [north, east, depth, heading rad]."""

    start: np.ndarray
    goal: np.ndarray
    limits: MotionLimits
    budget: Budget
