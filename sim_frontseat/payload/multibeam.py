"""The downward multibeam: a fan of beams across track, each ray cast into the world.

Beams are spread evenly over the full `swath` aperture, perpendicular to the heading (no
roll or pitch); each returns the first hit within `max_range`, its range blurred by seeded
Gaussian noise, as a sounding in north-east-depth. The rays are cast in truth, from where the
vehicle really is; the soundings are placed from where it believes it is, with the sound speed
it believes, so the navigation's error and a wrong sound speed (the outer beams curl: a
"smile") are in them, and a fraction of the returns are spikes from anywhere along the beam.
"""

from __future__ import annotations

import math

import numpy as np

from schemas.scenario import MultibeamSpec
from sim_frontseat.payload.world import World

NOMINAL_SOUND_SPEED_MPS = 1500.0  # the true sound speed of the simulated water
# The scenario seed's RNG streams of the sonar (see sim_frontseat/navigation.py for all).
NOISE_STREAM = 2
OUTLIER_STREAM = 4

# [north, east, heading_rad] of the pose soundings are placed from.
PlacedPose = tuple[float, float, float]


class MultibeamSonar:
    def __init__(self, spec: MultibeamSpec, world: World, seed: int) -> None:
        self.spec = spec
        self.world = world
        self.rng = np.random.default_rng([seed, NOISE_STREAM])
        self.outlier_rng = np.random.default_rng([seed, OUTLIER_STREAM])
        half = math.radians(spec.swath) / 2
        self.beam_angles_rad = np.linspace(-half, half, spec.beams)  # + to starboard
        # Steered with the believed sound speed c', a beam leaves at the true angle that
        # Snell's law gives in the true water c: sin(true) = (c / c') sin(nominal).
        believed = NOMINAL_SOUND_SPEED_MPS + spec.sound_speed_error
        self.range_factor = believed / NOMINAL_SOUND_SPEED_MPS  # c' / c: a time read as range
        self.true_angles_rad = (self.beam_angles_rad if spec.sound_speed_error == 0.0 else
                                np.arcsin(np.clip(np.sin(self.beam_angles_rad)
                                                  / self.range_factor, -1.0, 1.0)))

    def directions(self, heading_rad: float, angles_rad: np.ndarray | None = None) -> np.ndarray:
        """(beams, 3) unit vectors [n, e, down] of the fan at this heading; `angles_rad`:
        across-track beam angles (+ to starboard), the nominal ones when None."""
        starboard = np.array([-math.sin(heading_rad), math.cos(heading_rad), 0.0])
        down = np.array([0.0, 0.0, 1.0])
        a = (self.beam_angles_rad if angles_rad is None else angles_rad)[:, None]
        return np.sin(a) * starboard[None, :] + np.cos(a) * down[None, :]

    def ping(self, north_m: float, east_m: float, depth_m: float, heading_rad: float,
             placed: PlacedPose | None = None) -> np.ndarray:
        """Soundings (K, 3) [north, east, depth] of one ping cast from this true pose, placed
        from `placed` (the navigation's [north, east, heading]; None: the true pose); beams
        without a return are left out."""
        origin = np.array([north_m, east_m, depth_m])
        r = self.world.cast(origin, self.directions(heading_rad, self.true_angles_rad),
                            self.spec.max_range)
        hit = np.isfinite(r)
        r = r[hit] + self.rng.normal(0.0, self.spec.noise, size=int(hit.sum()))
        if self.spec.outliers > 0.0:
            # A spike: the return of something in the water column, or of multipath, at any
            # range along the beam, whatever the seabed's.
            spike = self.outlier_rng.random(r.size) < self.spec.outliers
            r[spike] = self.outlier_rng.uniform(0.0, self.spec.max_range, int(spike.sum()))
        if self.spec.sound_speed_error != 0.0:
            r = r * self.range_factor  # the two-way time, turned into range with c'
        if placed is not None:
            origin = np.array([placed[0], placed[1], depth_m])
            heading_rad = placed[2]
        # Each placed along its nominal angle: the sonar knows no other.
        return origin[None, :] + r[:, None] * self.directions(heading_rad)[hit]
