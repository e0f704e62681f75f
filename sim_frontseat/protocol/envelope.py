"""The frontseat's envelope: what it lets a commanded depth and speed be, whoever commands
them. Never deeper than max_depth, never closer to the seabed than min_altitude, looking
ahead by what the vehicle can climb; never faster than the vehicle's speed. It knows the
seabed only as something that says how deep it is below a point: our simulated world, which
both frontseats fly over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from schemas.scenario import VehicleSpec

# The envelope leaves room for the vehicle's own depth loop: it lags its command and needs
# some depth error to climb at full rate, so the terrain look-ahead assumes it climbs at only
# half its limit, and the clamp keeps a margin above min_altitude for the overshoot.
CLIMB_FRACTION = 0.5
ALTITUDE_MARGIN_M = 1.5
SAFE_DEPTH_EVERY_M = 0.75
# The terrain look-ahead: rings around the vehicle, in every direction it could turn to.
_RING_M = np.array([0.0, 3.0, 6.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0])
_DIRECTIONS = np.linspace(0.0, 2 * math.pi, 12, endpoint=False)
_RING_N = (_RING_M[:, None] * np.cos(_DIRECTIONS)[None, :]).ravel()
_RING_E = (_RING_M[:, None] * np.sin(_DIRECTIONS)[None, :]).ravel()
_RING_D = np.repeat(_RING_M, len(_DIRECTIONS))


class SeabedBelow(Protocol):
    def depth_below(self, north_m: np.ndarray, east_m: np.ndarray) -> np.ndarray:
        """The depth of whatever is directly below each point (seabed or a target's top)."""
        ...


@dataclass(frozen=True)
class Command:
    """What the frontseat's controllers are asked to hold."""

    heading_rad: float
    depth_m: float
    surge_mps: float


class Envelope:
    def __init__(self, spec: VehicleSpec, seabed: SeabedBelow) -> None:
        self.spec = spec
        self.seabed = seabed
        self._safe: tuple[tuple[float, float], float] | None = None  # where, and its depth

    def safe_depth(self, north_m: float, east_m: float) -> float:
        """The deepest depth that keeps min_altitude here and wherever the vehicle can get to
        before it could climb away, and max_depth. Looked up again every SAFE_DEPTH_EVERY_M of
        travel: in between the vehicle cannot lose more than a few centimetres of the margin."""
        here = (north_m, east_m)
        if self._safe is not None and math.dist(here, self._safe[0]) < SAFE_DEPTH_EVERY_M:
            return self._safe[1]
        spec = self.spec
        below = self.seabed.depth_below(north_m + _RING_N, east_m + _RING_E)
        climb = _RING_D / spec.speed * spec.max_vertical_speed * CLIMB_FRACTION
        floor = below - spec.min_altitude - ALTITUDE_MARGIN_M + climb
        depth = float(min(spec.max_depth, np.min(floor)))
        self._safe = (here, depth)
        return depth

    def clamp(self, cmd: Command, north_m: float, east_m: float) -> Command:
        """The command, within the envelope of a vehicle at (north_m, east_m)."""
        depth = min(max(cmd.depth_m, 0.0), max(self.safe_depth(north_m, east_m), 0.0))
        surge = min(max(cmd.surge_mps, 0.0), self.spec.speed)
        if depth == cmd.depth_m and surge == cmd.surge_mps:
            return cmd
        return Command(cmd.heading_rad, depth, surge)
