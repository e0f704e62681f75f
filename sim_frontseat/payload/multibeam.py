"""The downward multibeam: a fan of beams across track, each ray cast into the world.

Beams are spread evenly over the full `swath` aperture, perpendicular to the heading (no
roll or pitch); each returns the first hit within `max_range`, its range blurred by seeded
Gaussian noise, as a sounding in north-east-depth.
"""

from __future__ import annotations

import math

import numpy as np

from schemas.scenario import MultibeamSpec
from sim_frontseat.payload.world import World


class MultibeamSonar:
    def __init__(self, spec: MultibeamSpec, world: World, seed: int) -> None:
        self.spec = spec
        self.world = world
        self.rng = np.random.default_rng([seed, 2])
        half = math.radians(spec.swath) / 2
        self.beam_angles_rad = np.linspace(-half, half, spec.beams)  # + to starboard

    def directions(self, heading_rad: float) -> np.ndarray:
        """(beams, 3) unit vectors [n, e, down] of the fan at this heading."""
        starboard = np.array([-math.sin(heading_rad), math.cos(heading_rad), 0.0])
        down = np.array([0.0, 0.0, 1.0])
        a = self.beam_angles_rad[:, None]
        return np.sin(a) * starboard[None, :] + np.cos(a) * down[None, :]

    def ping(self, north_m: float, east_m: float, depth_m: float,
             heading_rad: float) -> np.ndarray:
        """Soundings (K, 3) [north, east, depth] of one ping; beams without a return are left
        out."""
        origin = np.array([north_m, east_m, depth_m])
        d = self.directions(heading_rad)
        r = self.world.cast(origin, d, self.spec.max_range)
        hit = np.isfinite(r)
        r = r[hit] + self.rng.normal(0.0, self.spec.noise, size=int(hit.sum()))
        return origin[None, :] + r[:, None] * d[hit]
