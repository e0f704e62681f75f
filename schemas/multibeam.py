"""One multibeam ping: the soundings of one swath, in north-east-depth."""

from __future__ import annotations

from pydantic import Field

from schemas.arrays import Array
from schemas.base import Message


class MultibeamPing(Message):
    """The seabed points one ping measured; beams without a return are left out."""

    t_s: float = Field(ge=0, description="mission time of the ping, s")
    seq: int = Field(ge=0, description="ping counter")
    north_m: float = Field(description="vehicle position at the ping")
    east_m: float
    depth_m: float
    heading_rad: float
    beams: int = Field(gt=0, description="beams fired, returns or not")
    position_sigma_m: float | None = Field(
        None, ge=0, description="the navigation's stated 1-sigma horizontal uncertainty at the "
        "ping, m; None: not stated")
    soundings: Array("<f4", None, 3) = Field(  # type: ignore[valid-type]
        description="(N, 3) [north, east, depth] of each return, m"
    )
