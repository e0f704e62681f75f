"""The vehicle's state and the backseat's setpoints."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Message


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
