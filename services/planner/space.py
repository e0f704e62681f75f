"""The planner's state space: states [north, east, depth, heading], the Dubins-airplane length
as the (asymmetric) distance, and steering along Dubins-airplane paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.planner.dubins import (
    AirplanePath,
    airplane_length,
    airplane_length_scalar,
    airplane_path,
    planar_path,
)


@dataclass(frozen=True)
class StateSpace:
    """Forward-only vehicle: turn radius (horizontal) and steepest flight-path angle."""

    turn_radius_m: float
    gamma_max_rad: float

    def path(self, a: np.ndarray, b: np.ndarray) -> AirplanePath:
        """The Dubins-airplane path from state a to state b."""
        return airplane_path(a, b, self.turn_radius_m, self.gamma_max_rad)

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Length of the shortest path from a to b (a lower bound where a fit is inexact)."""
        return airplane_length_scalar(a, b, self.turn_radius_m, self.gamma_max_rad)

    def distances_to(self, states: np.ndarray, b: np.ndarray) -> np.ndarray:
        """d(states[i] -> b) for states (N, 4)."""
        return airplane_length(states.T, b, self.turn_radius_m, self.gamma_max_rad)

    def distances_from(self, a: np.ndarray, states: np.ndarray) -> np.ndarray:
        """d(a -> states[i]) for states (N, 4)."""
        return airplane_length(a, states.T, self.turn_radius_m, self.gamma_max_rad)

    def distances_both(self, states: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(d(states[i] -> x), d(x -> states[i])) in one vectorised evaluation."""
        n = len(states)
        rep = np.broadcast_to(np.asarray(x, float), (n, 4))
        d = airplane_length(np.vstack([states, rep]).T, np.vstack([rep, states]).T,
                            self.turn_radius_m, self.gamma_max_rad)
        return d[:n], d[n:]

    def steer(self, a: np.ndarray, b: np.ndarray, max_step_m: float) -> np.ndarray:
        """A state at most max_step_m from a towards b (b itself, not a copy, if nearer).

        Along the planar Dubins path from a to b, as far as the step allows, climbing or
        diving towards b's depth as steeply as allowed: the path from a to that state is then
        the same planar path's start flown at one slope, so it is cheap and exact.
        """
        if self.distance(a, b) <= max_step_m:
            return b
        planar = planar_path((a[0], a[1], a[3]), (b[0], b[1], b[3]), self.turn_radius_m)
        tan_g = math.tan(self.gamma_max_rad)
        sigma = min(planar.length_m, max_step_m * math.cos(self.gamma_max_rad))
        dz = float(np.clip(b[2] - a[2], -sigma * tan_g, sigma * tan_g))
        r = self.turn_radius_m
        flat = AirplanePath((float(a[0]), float(a[1]), float(a[2]), float(a[3])), r,
                            tuple((turn, length, r) for turn, length in planar.segments), 0.0,
                            "low")
        out = flat.state_at(sigma)
        out[2] = a[2] + dz
        return out

    def interpolate(self, a: np.ndarray, b: np.ndarray, fraction: float) -> np.ndarray:
        """The state a fraction of the way along the path from a to b."""
        path = self.path(a, b)
        return path.state_at(fraction * path.length_m)
