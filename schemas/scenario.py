"""The scenario file (design 4.2): the vehicle, the world it flies in and its mission.

Field names are a public contract and are kept exactly as documented; angles are degrees
and headings clockwise from north, as in every file. A missing field takes its default (the
paper's mission for settings, empty for lists of things); anything unknown or impossible is
refused with a message that names the field.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, model_validator

from schemas.base import Model
from schemas.geometry import as_polygon, covers, problem, sample_inside

NorthEast = tuple[float, float]
LatLon = tuple[Annotated[float, Field(ge=-90.0, le=90.0)],
               Annotated[float, Field(ge=-180.0, le=180.0)]]

DEFAULT_AREA: list[NorthEast] = [(0.0, 0.0), (0.0, 400.0), (300.0, 400.0), (300.0, 0.0)]


class VehicleSpec(Model):
    speed: PositiveFloat = Field(1.5, description="surge speed, m/s")
    min_turn_radius: PositiveFloat = Field(15.0, description="m")
    max_vertical_speed: PositiveFloat = Field(0.3, description="m/s, climbing or diving")
    min_altitude: NonNegativeFloat = Field(4.0, description="m above the seabed, never less")
    max_depth: PositiveFloat = Field(100.0, description="m")

    @model_validator(mode="after")
    def _can_climb_at_speed(self) -> VehicleSpec:
        if self.max_vertical_speed >= self.speed:
            raise ValueError(
                f"max_vertical_speed {self.max_vertical_speed} m/s must be below "
                f"speed {self.speed} m/s"
            )
        return self


class Hill(Model):
    """A Gaussian bump; height > 0 makes the seabed shallower."""

    center: NorthEast
    height: float = Field(description="m")
    sigma: PositiveFloat = Field(description="m")


class Seabed(Model):
    depth: PositiveFloat = Field(45.0, description="m, at north = east = 0")
    slope: tuple[float, float] = Field(
        (0.0, 0.0), description="d(depth)/d(north), d(depth)/d(east)"
    )
    hills: list[Hill] = Field(default_factory=list)
    roughness: NonNegativeFloat = Field(0.05, description="std of small-scale noise, m")

    def depth_at(self, north: float | np.ndarray, east: float | np.ndarray) -> np.ndarray:
        """The smooth seabed (m, positive down): plane and hills, without the roughness."""
        n = np.asarray(north, dtype=float)
        e = np.asarray(east, dtype=float)
        d = self.depth + self.slope[0] * n + self.slope[1] * e
        for h in self.hills:
            r2 = (n - h.center[0]) ** 2 + (e - h.center[1]) ** 2
            d = d - h.height * np.exp(-r2 / (2.0 * h.sigma**2))
        return d


class BoxTarget(Model):
    kind: Literal["box"]
    center: NorthEast
    size: tuple[PositiveFloat, PositiveFloat, PositiveFloat] = Field(
        description="[length, width, height], m"
    )
    yaw: float = Field(0.0, description="degrees, heading of the length axis")


class CylinderTarget(Model):
    """An upright cylinder standing on the seabed."""

    kind: Literal["cylinder"]
    center: NorthEast
    radius: PositiveFloat = Field(description="m")
    height: PositiveFloat = Field(description="m")


Target = Annotated[BoxTarget | CylinderTarget, Field(discriminator="kind")]


class Survey(Model):
    area: list[NorthEast] = Field(
        default_factory=lambda: list(DEFAULT_AREA), description="polygon, [north, east]"
    )
    depth: PositiveFloat = Field(10.0, description="m")
    lane_spacing: PositiveFloat = Field(70.0, description="m between lanes")
    lane_heading: float = Field(0.0, description="degrees; lanes run along this heading")
    skip_lanes: list[NonNegativeInt] = Field(default_factory=list)
    sonar_off: list[tuple[NonNegativeFloat, NonNegativeFloat]] = Field(
        default_factory=list, description="[[from_s, to_s], ...] mission-time windows"
    )

    @model_validator(mode="after")
    def _area_and_windows(self) -> Survey:
        if len(self.area) < 3:
            raise ValueError(f"area has {len(self.area)} corners, a polygon needs at least 3")
        wrong = problem(self.area)
        if wrong is not None:
            raise ValueError(f"area {wrong}")
        for k, (t0, t1) in enumerate(self.sonar_off):
            if t1 <= t0:
                raise ValueError(f"sonar_off[{k}] ends ({t1} s) before it starts ({t0} s)")
        return self


class MultibeamSpec(Model):
    beams: int = Field(256, ge=2, le=4096)
    swath: float = Field(120.0, gt=0, lt=180, description="full across-track aperture, degrees")
    max_range: PositiveFloat = Field(150.0, description="m")
    rate: PositiveFloat = Field(2.0, description="pings per second")
    noise: NonNegativeFloat = Field(0.05, description="range noise std, m")
    outliers: float = Field(
        0.0, ge=0.0, le=0.5, description="fraction of soundings that are spikes: a return from "
        "anywhere along the beam (fish, bubbles, multipath), not from the seabed")
    sound_speed_error: float = Field(
        0.0, ge=-100.0, le=100.0, description="m/s: the sound speed used to steer the beams and "
        "turn ranges into positions is off by this much (the outer beams curl: a smile)")

    def as_known(self) -> MultibeamSpec:
        """The sonar as the backseat knows it: its artefacts are the water's, not settings."""
        return self.model_copy(update={"outliers": 0.0, "sound_speed_error": 0.0})


class Tide(Model):
    """A tidal stream: A sin(2 pi t / period) along a heading, t in mission seconds."""

    amplitude: NonNegativeFloat = Field(0.0, description="m/s")
    period: PositiveFloat = Field(44712.0, description="s; the lunar M2 tide is 12.42 h")
    heading: float = Field(0.0, description="degrees, clockwise from north, where it sets "
                           "while the sine is positive")


class Ocean(Model):
    """The water the vehicle moves through: a current, the same at all depths."""

    current: NorthEast = Field((0.0, 0.0), description="[north, east] m/s, steady")
    tide: Tide | None = None

    @property
    def still(self) -> bool:
        return self.current == (0.0, 0.0) and (self.tide is None or self.tide.amplitude == 0.0)

    def strongest_mps(self) -> float:
        """The most the water ever sets the vehicle, m/s."""
        return math.hypot(*self.current) + (self.tide.amplitude if self.tide else 0.0)

    def current_at(self, t_s: float) -> NorthEast:
        """[north, east] m/s at mission time t_s."""
        n, e = self.current
        if self.tide is not None and self.tide.amplitude:
            a = self.tide.amplitude * math.sin(2.0 * math.pi * t_s / self.tide.period)
            h = math.radians(self.tide.heading)
            n, e = n + a * math.cos(h), e + a * math.sin(h)
        return (n, e)


class Navigation(Model):
    """The vehicle's own position estimate (a DVL-aided INS), not the truth: it dead-reckons the
    velocity over ground it measures."""

    velocity_scale_error: float = Field(
        0.0, ge=-0.1, le=0.1, description="fraction: the speed over ground it integrates reads "
        "this much high (negative: low)")
    heading_bias: float = Field(
        0.0, ge=-10.0, le=10.0, description="degrees: the heading it steers and dead-reckons "
        "with is off by this much")
    random_walk: NonNegativeFloat = Field(
        0.0, le=5.0, description="m/sqrt(s): white velocity noise integrated into position")

    @property
    def perfect(self) -> bool:
        return (self.velocity_scale_error == 0.0 and self.heading_bias == 0.0
                and self.random_walk == 0.0)


class FrontseatSpec(Model):
    handover_deadline: PositiveFloat = Field(10.0, description="s, survey end to first setpoint")
    setpoint_timeout: PositiveFloat = Field(3.0, description="s without setpoints")
    mission_timeout: PositiveFloat = Field(7200.0, description="s; then the vehicle surfaces")
    loiter_radius: PositiveFloat = Field(25.0, description="m, the idle circle")


class Inspection(Model):
    target_clearance: PositiveFloat = Field(15.0, description="m above a target's top")
    min_target_height: PositiveFloat = Field(0.5, description="m above the local seabed plane")
    gap_cell: PositiveFloat = Field(5.0, description="m, side of a gap-grid cell")
    min_soundings: int = Field(1, ge=1, description="fewer soundings than this make a gap")


class Scenario(Model):
    name: str = "paper-wreck"
    seed: int = 7
    start: NorthEast = Field((-30.0, 0.0), description="[north, east] where the vehicle dives")
    origin: LatLon | None = Field(
        None, description="[lat, lon] degrees (WGS84) of north = east = 0, for frontseats and "
        "maps that speak geodetic positions; none: the frontseat's own start")
    vehicle: VehicleSpec = Field(default_factory=VehicleSpec)
    seabed: Seabed = Field(default_factory=Seabed)
    targets: list[Target] = Field(default_factory=list)
    survey: Survey = Field(default_factory=Survey)
    multibeam: MultibeamSpec = Field(default_factory=MultibeamSpec)
    frontseat: FrontseatSpec = Field(default_factory=FrontseatSpec)
    inspection: Inspection = Field(default_factory=Inspection)
    ocean: Ocean = Field(default_factory=Ocean)
    navigation: Navigation = Field(default_factory=Navigation)

    @model_validator(mode="after")
    def _water_lets_it_steer(self) -> Scenario:
        strongest = self.ocean.strongest_mps()
        if strongest >= 0.8 * self.vehicle.speed:
            raise ValueError(
                f"ocean: the current reaches {strongest:.2f} m/s, too close to vehicle.speed "
                f"{self.vehicle.speed} m/s for the vehicle to hold a line (keep it below 80 %)")
        return self

    @model_validator(mode="after")
    def _survey_depth_fits(self) -> Scenario:
        if self.survey.depth > self.vehicle.max_depth:
            raise ValueError(
                f"survey.depth {self.survey.depth} m is deeper than "
                f"vehicle.max_depth {self.vehicle.max_depth} m"
            )
        poly = as_polygon(self.survey.area)
        extent = float(np.max(poly.max(axis=0) - poly.min(axis=0)))
        pts = sample_inside(poly, max(extent / 200.0, 1.0))
        if self.seabed.hills:
            centers = np.asarray([h.center for h in self.seabed.hills], dtype=float)
            # A hill's top on an edge is still over the area.
            pts = np.vstack([pts, centers[covers(poly, centers[:, 0], centers[:, 1])]])
        seabed = self.seabed.depth_at(pts[:, 0], pts[:, 1])
        k = int(np.argmin(seabed))
        if seabed[k] <= self.survey.depth:
            raise ValueError(
                f"survey.depth {self.survey.depth} m is at or below the seabed, which is "
                f"{seabed[k]:.1f} m deep at [{pts[k, 0]:.0f}, {pts[k, 1]:.0f}]"
            )
        return self
