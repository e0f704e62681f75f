"""The vehicle's own navigation (a DVL-aided INS), kept apart from the truth: it dead-reckons
the velocity over ground its DVL measures, read with the scenario's scale error, turned by its
heading bias and blurred by its random walk. Pure: seeded, no bus and no clock.

What it measures over one step is the true displacement over ground (the current included:
bottom track sees the seabed, not the water), scaled by (1 + velocity_scale_error) and rotated
by heading_bias (it turns body-frame velocity into north-east with a heading off by the bias),
plus white velocity noise: position increments N(0, random_walk^2 dt) on each axis. A constant
scale error and bias therefore distort the map consistently, p_est = p0 + (1+s) R(b) (p - p0)
whatever the path, so a place revisited is estimated where it was the first time; only the
random walk moves a revisit. Depth (pressure) and altitude (DVL range) stay true.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from schemas.scenario import Navigation
from sim_frontseat.protocol.envelope import Command
from sim_frontseat.vehicle import TWO_PI, VehicleState

# The scenario seed's RNG streams: 1 the seabed's roughness, 2 the sonar's range noise, 3 this
# estimator's random walk, 4 the sonar's outliers. A stream of its own never shifts another's.
NAVIGATION_STREAM = 3


@dataclass(frozen=True)
class Estimate:
    """Where the vehicle believes it is: `state` has the estimated north, east and heading, and
    the true depth, surge and rates; the velocity over ground as measured; the stated 1-sigma
    horizontal uncertainty."""

    state: VehicleState
    velocity_north_mps: float
    velocity_east_mps: float
    sigma_m: float


class DeadReckoning:
    """The estimate of one vehicle, started at the true position where it dives (its GPS fix
    on the surface) and stepped with the truth it cannot see directly."""

    def __init__(self, spec: Navigation, seed: int, truth: VehicleState,
                 velocity_mps: tuple[float, float]) -> None:
        self.spec = spec
        self.perfect = spec.perfect
        self.scale = 1.0 + spec.velocity_scale_error
        self.bias_rad = math.radians(spec.heading_bias)
        # The fraction of distance travelled that scale error and bias put off, as one number:
        # |(1+s) R(b) - I| ~ hypot(s, sin b) for the small errors a DVL has.
        self.error_per_m = math.hypot(spec.velocity_scale_error, math.sin(self.bias_rad))
        self.rng = np.random.default_rng([seed, NAVIGATION_STREAM])
        self.north_m, self.east_m = truth.north_m, truth.east_m
        self.distance_m = 0.0  # over ground, as measured
        self.elapsed_s = 0.0
        self.estimate = self._estimate(truth, velocity_mps)

    def measure(self, north: float, east: float) -> tuple[float, float]:
        """A true [north, east] vector over ground as the navigation reads it."""
        c, s = math.cos(self.bias_rad), math.sin(self.bias_rad)
        return (self.scale * (north * c - east * s), self.scale * (north * s + east * c))

    def sigma_m(self) -> float:
        """The stated 1-sigma horizontal uncertainty: the systematic part grows with distance,
        the random walk's with the square root of time."""
        return math.sqrt((self.error_per_m * self.distance_m) ** 2
                         + self.spec.random_walk ** 2 * self.elapsed_s)

    def step(self, before: VehicleState, after: VehicleState,
             velocity_mps: tuple[float, float], dt_s: float) -> Estimate:
        """One step of the truth, from `before` to `after` in `dt_s`; `velocity_mps`: the true
        velocity over ground at its end."""
        self.elapsed_s += dt_s
        if not self.perfect:
            dn, de = self.measure(after.north_m - before.north_m, after.east_m - before.east_m)
            self.distance_m += math.hypot(dn, de)
            if self.spec.random_walk > 0.0:
                walk = self.rng.normal(0.0, self.spec.random_walk * math.sqrt(dt_s), size=2)
                dn, de = dn + float(walk[0]), de + float(walk[1])
            self.north_m += dn
            self.east_m += de
        self.estimate = self._estimate(after, velocity_mps)
        return self.estimate

    def _estimate(self, truth: VehicleState, velocity_mps: tuple[float, float]) -> Estimate:
        if self.perfect:
            # The truth itself, bit for bit: a scenario without navigation errors flies as it
            # always has.
            return Estimate(truth, velocity_mps[0], velocity_mps[1], 0.0)
        vn, ve = self.measure(*velocity_mps)
        state = replace(truth, north_m=self.north_m, east_m=self.east_m,
                        heading_rad=(truth.heading_rad + self.bias_rad) % TWO_PI)
        return Estimate(state, vn, ve, self.sigma_m())

    def true_command(self, cmd: Command) -> Command:
        """A command in the navigation's heading frame, as the vehicle's true heading loop holds
        it: the heading it steers by reads the bias high, so it holds command - bias."""
        if self.bias_rad == 0.0:
            return cmd
        return replace(cmd, heading_rad=(cmd.heading_rad - self.bias_rad) % TWO_PI)
