"""The programmed survey as DUNE flies it: our lanes (the same `survey_legs` our simulated
frontseat flies) as a chain of waypoints at survey depth and speed, then the maneuver that
hands the vehicle to the backseat (pure: the IMC messages are made in `imc.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

from schemas.geodesy import LocalFrame
from schemas.scenario import Scenario
from sim_frontseat.protocol.survey import survey_legs

HANDOVER_ID = "backseat"  # the plan's last maneuver: FollowReference


@dataclass(frozen=True)
class Waypoint:
    maneuver_id: str  # "dive", "lane3.0", "transit2": what the frontseat is doing there
    lat_rad: float
    lon_rad: float
    depth_m: float
    speed_mps: float

    @property
    def kind(self) -> str:
        return self.maneuver_id.rstrip("0123456789.")


def waypoints(scenario: Scenario, frame: LocalFrame) -> list[Waypoint]:
    """One waypoint at the end of each leg, in order; ids name the leg (lanes cut into pieces
    by the area get `laneK.P`)."""
    out: list[Waypoint] = []
    pieces: dict[int, int] = {}
    transits = 0
    for leg in survey_legs(scenario):
        if leg.kind == "lane":
            assert leg.lane is not None
            p = pieces[leg.lane] = pieces.get(leg.lane, -1) + 1
            mid = f"lane{leg.lane}.{p}"
        elif leg.kind == "transit":
            mid, transits = f"transit{transits}", transits + 1
        else:
            mid = leg.kind
        lat, lon = frame.to_geodetic(*leg.end)
        out.append(Waypoint(mid, lat, lon, scenario.survey.depth, scenario.vehicle.speed))
    return out
