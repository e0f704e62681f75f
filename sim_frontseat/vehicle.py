"""The simulated torpedo AUV: it cannot do what the planner must not ask of it.

Surge follows its command with a first-order lag; the yaw rate never exceeds surge /
min_turn_radius, so the turn radius never drops below the minimum; the depth rate never
exceeds max_vertical_speed; there is no lateral motion through the water. The ocean's
current (steady, plus the tide, at mission time) adds to the velocity over ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from schemas.scenario import Ocean, VehicleSpec
from sim_frontseat.protocol.envelope import Command

TWO_PI = 2.0 * math.pi

# Response of the vehicle's own low-level loops; typical of a 2-3 m survey AUV.
SURGE_TIME_CONSTANT_MISSION_S = 3.0
YAW_RATE_TIME_CONSTANT_MISSION_S = 0.7
DEPTH_RATE_TIME_CONSTANT_MISSION_S = 1.5
HEADING_GAIN = 0.6  # commanded yaw rate per radian of heading error, 1/s
DEPTH_GAIN = 0.15  # commanded depth rate per metre of depth error, 1/s


def wrap_angle(a: float) -> float:
    """An angle in [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


@dataclass(frozen=True)
class VehicleState:
    north_m: float
    east_m: float
    depth_m: float
    heading_rad: float  # in [0, 2 pi)
    surge_mps: float = 0.0
    yaw_rate_rps: float = 0.0
    depth_rate_mps: float = 0.0


class Vehicle:
    """Integrates the vehicle's motion; `step` never breaks the limits of `spec`."""

    def __init__(self, spec: VehicleSpec, state: VehicleState,
                 ocean: Ocean | tuple[float, float] | None = None) -> None:
        """`ocean`: the water, or a steady [north, east] current in m/s; None: still water."""
        self.spec = spec
        self.state = state
        self.ocean = (ocean if isinstance(ocean, Ocean) else
                      Ocean() if ocean is None else Ocean(current=ocean))

    def ground_velocity_mps(self, t_s: float) -> tuple[float, float]:
        """[north, east] velocity over ground now: surge along the heading plus the water's."""
        s = self.state
        cn, ce = self.ocean.current_at(t_s)
        return (s.surge_mps * math.cos(s.heading_rad) + cn,
                s.surge_mps * math.sin(s.heading_rad) + ce)

    def max_yaw_rate(self, surge_mps: float) -> float:
        return abs(surge_mps) / self.spec.min_turn_radius

    def step(self, cmd: Command, dt_s: float, t_s: float = 0.0) -> VehicleState:
        """One step of `dt_s` from mission time `t_s` (the current's time)."""
        s = self.state
        spec = self.spec
        # Surge: first-order towards the command, never backwards, never above the spec speed.
        target_u = min(max(cmd.surge_mps, 0.0), spec.speed)
        u = target_u + (s.surge_mps - target_u) * math.exp(-dt_s / SURGE_TIME_CONSTANT_MISSION_S)
        # Heading: a rate-limited proportional loop; the limit is what keeps the turn radius.
        r_max = self.max_yaw_rate(u)
        r_cmd = max(-r_max, min(r_max, HEADING_GAIN * wrap_angle(cmd.heading_rad - s.heading_rad)))
        r = r_cmd + (s.yaw_rate_rps - r_cmd) * math.exp(-dt_s / YAW_RATE_TIME_CONSTANT_MISSION_S)
        r = max(-r_max, min(r_max, r))
        # Depth: a rate-limited proportional loop, the surface as a hard floor.
        w_max = spec.max_vertical_speed
        w_cmd = max(-w_max, min(w_max, DEPTH_GAIN * (cmd.depth_m - s.depth_m)))
        lag = math.exp(-dt_s / DEPTH_RATE_TIME_CONSTANT_MISSION_S)
        w = w_cmd + (s.depth_rate_mps - w_cmd) * lag
        w = max(-w_max, min(w_max, w))
        # Position: exact for an arc at constant u and r over the step.
        heading = s.heading_rad
        if abs(r) > 1e-9:
            dn = u / r * (math.sin(heading + r * dt_s) - math.sin(heading))
            de = u / r * (math.cos(heading) - math.cos(heading + r * dt_s))
        else:
            dn = u * math.cos(heading) * dt_s
            de = u * math.sin(heading) * dt_s
        depth = s.depth_m + w * dt_s
        if depth < 0.0:
            depth, w = 0.0, 0.0
        # The water sets the vehicle as it was at the step's start (a tide changes over hours).
        current_n, current_e = self.ocean.current_at(t_s)
        self.state = replace(
            s,
            north_m=s.north_m + dn + current_n * dt_s,
            east_m=s.east_m + de + current_e * dt_s,
            depth_m=depth,
            heading_rad=(heading + r * dt_s) % TWO_PI,
            surge_mps=u,
            yaw_rate_rps=r,
            depth_rate_mps=w,
        )
        return self.state
