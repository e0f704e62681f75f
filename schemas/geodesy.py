"""Geodetic positions (WGS84 latitude, longitude) to the scenario's local north/east and back.

Exact on the ellipsoid: through Earth-centred coordinates and the local tangent plane at the
scenario's `origin`, at the sea surface (depth is carried apart). Radians inside, as
everywhere in the code; the scenario file gives its origin in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# WGS84 (NIMA TR8350.2): semi-major axis and flattening.
A_M = 6378137.0
F = 1.0 / 298.257223563
E2 = F * (2.0 - F)  # first eccentricity squared


def to_ecef(lat_rad: float, lon_rad: float, height_m: float = 0.0) -> tuple[float, float, float]:
    sl, cl = math.sin(lat_rad), math.cos(lat_rad)
    n = A_M / math.sqrt(1.0 - E2 * sl * sl)  # prime-vertical radius of curvature
    return ((n + height_m) * cl * math.cos(lon_rad), (n + height_m) * cl * math.sin(lon_rad),
            (n * (1.0 - E2) + height_m) * sl)


def from_ecef(x: float, y: float, z: float) -> tuple[float, float, float]:
    """(lat, lon, height) of an Earth-centred point; a few fixed-point rounds reach well under
    a micrometre for points near the surface."""
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - E2))
    h = 0.0
    for _ in range(6):
        sl = math.sin(lat)
        n = A_M / math.sqrt(1.0 - E2 * sl * sl)
        h = p / math.cos(lat) - n
        lat = math.atan2(z, p * (1.0 - E2 * n / (n + h)))
    return lat, lon, h


@dataclass(frozen=True)
class LocalFrame:
    """North/east (m) on the tangent plane at a geodetic origin, and back."""

    lat_rad: float
    lon_rad: float

    @classmethod
    def from_degrees(cls, lat_deg: float, lon_deg: float) -> LocalFrame:
        return cls(math.radians(lat_deg), math.radians(lon_deg))

    def _axes(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        sl, cl = math.sin(self.lat_rad), math.cos(self.lat_rad)
        so, co = math.sin(self.lon_rad), math.cos(self.lon_rad)
        north = (-sl * co, -sl * so, cl)
        east = (-so, co, 0.0)
        up = (cl * co, cl * so, sl)
        return north, east, up

    def to_local(self, lat_rad: float, lon_rad: float) -> tuple[float, float]:
        """(north_m, east_m) of a point at the sea surface."""
        o = to_ecef(self.lat_rad, self.lon_rad)
        p = to_ecef(lat_rad, lon_rad)
        d = (p[0] - o[0], p[1] - o[1], p[2] - o[2])
        north, east, _ = self._axes()
        return (sum(a * b for a, b in zip(north, d, strict=True)),
                sum(a * b for a, b in zip(east, d, strict=True)))

    def to_geodetic(self, north_m: float, east_m: float) -> tuple[float, float]:
        """(lat_rad, lon_rad) of the sea-surface point at this north/east: the tangent-plane
        point is taken down (or up) to the ellipsoid along its own normal."""
        o = to_ecef(self.lat_rad, self.lon_rad)
        north, east, up = self._axes()
        # A plane point sits above the curved surface; find the surface point whose tangent-
        # plane coordinates are these (the height correction is along `up`: a few rounds).
        lat, lon = self.lat_rad, self.lon_rad
        for _ in range(5):
            p = to_ecef(lat, lon)
            d = (p[0] - o[0], p[1] - o[1], p[2] - o[2])
            h_plane = sum(a * b for a, b in zip(up, d, strict=True))
            q = tuple(o[i] + north_m * north[i] + east_m * east[i] + h_plane * up[i]
                      for i in range(3))
            lat, lon, _ = from_ecef(*q)
        return lat, lon
