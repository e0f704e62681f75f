"""The vehicle's state and the backseat's setpoints."""

from __future__ import annotations

import math

from pydantic import Field

from schemas.base import Message, Model


class NavState(Message):
    """Navigation solution of the vehicle, published by the frontseat (10 Hz mission time)."""

    t_s: float = Field(ge=0, description="mission time, s")
    north_m: float
    east_m: float
    depth_m: float = Field(description="positive down from the surface, m")
    altitude_m: float | None = Field(
        default=None, ge=0, description="above whatever is below, m; None without bottom lock"
    )
    heading_rad: float = Field(description="clockwise from north, radians in [0, 2 pi)")
    surge_mps: float = Field(description="forward speed through the water, m/s")
    depth_rate_mps: float = Field(description="d(depth)/dt, positive diving, m/s")
    yaw_rate_rps: float = Field(default=0.0, description="d(heading)/dt, rad/s")
    velocity_north_mps: float | None = Field(
        default=None, description="velocity over ground, as the navigation measures it (a DVL's "
        "bottom track): with a current it is not along the heading, m/s; None: not measured")
    velocity_east_mps: float | None = Field(default=None, description="as velocity_north_mps")
    position_sigma_m: float | None = Field(
        default=None, ge=0, description="the navigation's own stated 1-sigma horizontal "
        "uncertainty of north_m and east_m, m (it grows with distance travelled); None: not "
        "stated")

    def course_rad(self) -> float:
        """Direction of travel over ground, clockwise from north: the heading when no velocity
        over ground is measured."""
        vn, ve = self.velocity_north_mps, self.velocity_east_mps
        if vn is None or ve is None or math.hypot(vn, ve) < 1e-3:
            return self.heading_rad
        return math.atan2(ve, vn) % (2 * math.pi)


class Setpoint(Message):
    """What the backseat asks the frontseat to hold: heading, depth and surge speed."""

    t_s: float = Field(ge=0, description="mission time when sent, s")
    heading_rad: float = Field(description="clockwise from north, radians")
    depth_m: float = Field(description="positive down, m")
    surge_mps: float = Field(ge=0, description="forward speed, m/s")
    source: str = Field(default="", max_length=64, description="who sent it, for the logs")
    nav_t_s: float | None = Field(
        default=None, ge=0, description="mission time of the navigation it answers, s: the "
        "simulated frontseat steps in lockstep with the backseat's answers; None: not known")


class RelocationOutcome(Model):
    """One target looked for again before its pass, and where the pass went."""

    target_id: int = Field(ge=0)
    t_s: float = Field(ge=0, description="mission time of the answer, s")
    seen: bool = Field(description="false: not seen again; the pass went where the drift "
                       "estimate put the target")
    shift_m: tuple[float, float] | None = Field(
        None, description="[north, east] from where the survey found it to where it was seen")
    pass_center_m: tuple[float, float] = Field(description="[north, east] the pass is over, m")
    reason: str = Field("", max_length=300)


class DriftEstimate(Message):
    """The backseat's estimate of how far its navigation has drifted since the survey: what
    the survey placed at p is now at p + shift_m in the navigation frame. From targets seen
    again (the mission handler publishes it; the detector files new soundings back into the
    survey's frame with it)."""

    t_s: float = Field(ge=0, description="mission time of the estimate, s")
    shift_m: tuple[float, float] = Field(description="[north, east], m")
    sigma_m: float = Field(ge=0, description="1-sigma of each component, m")
    updates: int = Field(ge=0, description="targets seen again that went into it")
    relocations: list[RelocationOutcome] = Field(
        default_factory=list, description="every target looked for again so far, in order")
