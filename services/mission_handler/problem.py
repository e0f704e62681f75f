"""What the planner is asked to keep to: the vehicle's limits with room for the follower's
tracking, and every target found as an obstacle."""

from __future__ import annotations

from schemas.bathymetry import BathymetryModel
from schemas.detection import DetectionReport
from schemas.planning import Obstacle, VehicleLimits
from services.mission_handler.params import HandlerParams


def limits(params: HandlerParams) -> VehicleLimits:
    v, p = params.mission.vehicle, params
    return VehicleLimits(speed_mps=v.speed,
                         min_turn_radius_m=v.min_turn_radius * p.turn_radius_factor,
                         max_vertical_speed_mps=v.max_vertical_speed * p.vertical_speed_factor,
                         min_altitude_m=v.min_altitude, max_depth_m=v.max_depth)


def obstacles(report: DetectionReport | None, bathymetry: BathymetryModel | None,
              margin_m: float) -> list[Obstacle]:
    """Every target found, as a box inflated by the margin, from its top to its foot."""
    if report is None:
        return []
    out = []
    m = margin_m
    for t in report.targets:
        foot = (float(bathymetry.depth_at(*t.center_m)) if bathymetry
                else t.top_depth_m + t.size_m[2])
        out.append(Obstacle(center_m=t.center_m, size_m=(t.size_m[0] + 2 * m,
                            t.size_m[1] + 2 * m), yaw_rad=t.yaw_rad,
                            top_depth_m=t.top_depth_m - m, bottom_depth_m=foot + 1.0))
    return out
