"""The follower in a current: its paths held with the vehicle crabbing, the setpoints of still
water unchanged bit for bit, and the current's estimate on its own.

Flights close the loop through the follower's own step (PathQueue) and the simulated vehicle,
the navigation being the vehicle's true state with its velocity over ground (surge along the
heading plus the current), as a bottom-tracking DVL measures it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from schemas.nav import NavState, Setpoint
from schemas.planning import FollowPath, Route
from schemas.scenario import VehicleSpec
from services.path_follower.current import CRAB_THRESHOLD_RAD, CurrentEstimate
from services.path_follower.los import IntegralLos, LosParams
from services.path_follower.path import Polyline
from services.path_follower.queue import PathQueue
from sim_frontseat.protocol.envelope import Command
from sim_frontseat.vehicle import Vehicle, VehicleState
from tests.helpers.budget import examples

SPEC = VehicleSpec()  # 1.5 m/s, 15 m turns
NAV_PERIOD_S = 0.1  # the frontseat's 10 Hz, each fix answered
DEPTH_M = 10.0


def nav_of(t_s: float, s: VehicleState, current: tuple[float, float] | None,
           speed_scale: float = 1.0) -> NavState:
    """The navigation of a true state; `current` None: no velocity over ground measured.
    `speed_scale`: the measured velocity's scale (a DVL's scale error)."""
    vel = {}
    if current is not None:
        vel = {"velocity_north_mps": speed_scale * (s.surge_mps * math.cos(s.heading_rad)
                                                    + current[0]),
               "velocity_east_mps": speed_scale * (s.surge_mps * math.sin(s.heading_rad)
                                                   + current[1])}
    return NavState(t_s=t_s, north_m=s.north_m, east_m=s.east_m, depth_m=s.depth_m,
                    altitude_m=None, heading_rad=s.heading_rad, surge_mps=s.surge_mps,
                    depth_rate_mps=s.depth_rate_mps, yaw_rate_rps=s.yaw_rate_rps, **vel)


def fly(points: np.ndarray, current: tuple[float, float], measured: bool = True,
        start: VehicleState | None = None, seconds: float = 3000.0, speed_scale: float = 1.0,
        ) -> tuple[np.ndarray, list[Setpoint], PathQueue]:
    """Fly a path through the follower in a steady current; cross-track per fix and the
    setpoints. `measured` False: the navigation gives no velocity over ground (the law
    alone, as before the compensation)."""
    queue = PathQueue(LosParams())
    queue.receive(FollowPath(t_s=0.0, path=Route(path_id="p", points=points,
                                                 speed_mps=SPEC.speed)))
    if start is None:
        d = points[1, :2] - points[0, :2]
        start = VehicleState(points[0, 0], points[0, 1], DEPTH_M,
                             math.atan2(d[1], d[0]) % (2 * math.pi), surge_mps=SPEC.speed)
    vehicle = Vehicle(SPEC, start, current)
    t, cross, setpoints = 0.0, [], []
    while t < seconds and queue.done == []:
        nav = nav_of(t, vehicle.state, current if measured else None, speed_scale)
        step = queue.step(t, nav, "test", in_control=True)
        assert step.setpoint is not None
        setpoints.append(step.setpoint)
        cross.append(queue._cross_track_m)
        sp = step.setpoint
        vehicle.step(Command(sp.heading_rad, sp.depth_m, sp.surge_mps), NAV_PERIOD_S)
        t = round(t + NAV_PERIOD_S, 9)
    assert queue.done == ["p"], "the path was flown to its end"
    return np.array(cross), setpoints, queue


def line(length_m: float = 1500.0, heading_rad: float = 0.0) -> np.ndarray:
    s = np.arange(0.0, length_m, 1.0)
    return np.column_stack([s * math.cos(heading_rad), s * math.sin(heading_rad),
                            np.full_like(s, DEPTH_M)])


def lawnmower(legs: int = 4, leg_m: float = 400.0, spacing_m: float = 80.0) -> np.ndarray:
    """Legs north and back south, joined by half circles of spacing / 2: the cross current
    changes side at every turn."""
    r = spacing_m / 2
    parts = []
    for k in range(legs):
        s = np.arange(0.0, leg_m, 1.0)
        north = s if k % 2 == 0 else leg_m - s
        parts.append(np.column_stack([north, np.full_like(s, k * spacing_m)]))
        if k < legs - 1:
            th = np.linspace(0.0, math.pi, int(math.pi * r))[1:-1]
            end, way = (leg_m, 1.0) if k % 2 == 0 else (0.0, -1.0)
            parts.append(np.column_stack([end + way * r * np.sin(th),
                                          k * spacing_m + r - r * np.cos(th)]))
    pts = np.vstack(parts)
    return np.column_stack([pts, np.full(len(pts), DEPTH_M)])


def circle_arc(radius_m: float = 60.0, turns: float = 1.25) -> np.ndarray:
    """A starboard circle from the origin, heading north: every angle to the current."""
    th = np.linspace(0.0, turns * 2 * math.pi, int(turns * 2 * math.pi * radius_m))
    return np.column_stack([radius_m * np.sin(th), radius_m - radius_m * np.cos(th),
                            np.full_like(th, DEPTH_M)])


def stats(cross: np.ndarray, settle_s: float) -> tuple[float, float]:
    """(max, rms) of |cross-track| after the first settle_s."""
    tail = cross[int(settle_s / NAV_PERIOD_S):]
    return float(np.abs(tail).max()), float(np.sqrt(np.mean(tail ** 2)))


# -- still water: the setpoints of today, bit for bit ---------------------------------------

def law_alone(points: np.ndarray, navs: list[NavState]) -> list[tuple[float, float, float]]:
    """The LOS law without any compensation, as the follower flew before: (heading, depth,
    along) per fix."""
    los = IntegralLos(Polyline(points), LosParams())
    out = []
    for nav in navs:
        g = los.update(nav.t_s, nav.north_m, nav.east_m)
        out.append((g.heading_rad, g.depth_m, g.along_m))
    return out


@examples(8)
@given(path_heading=st.floats(0, 2 * math.pi), offset_m=st.floats(-40, 40),
       heading_off=st.floats(-1.5, 1.5), speed_scale=st.floats(0.9, 1.1),
       measured=st.booleans())
def test_in_still_water_the_setpoints_are_the_law_s_alone_bit_for_bit(
        path_heading, offset_m, heading_off, speed_scale, measured):
    """No velocity over ground, or one along the heading (of any scale, as a DVL's error
    makes it): exactly the setpoints the law alone gives, on a path with a turn in it."""
    out = line(150.0, path_heading)
    h2 = path_heading + 1.2
    back = out[-1] + np.column_stack([np.arange(1.0, 150.0) * math.cos(h2),
                                      np.arange(1.0, 150.0) * math.sin(h2),
                                      np.zeros(149)])
    points = np.vstack([out, back])
    start = VehicleState(-offset_m * math.sin(path_heading), offset_m * math.cos(path_heading),
                         DEPTH_M, (path_heading + heading_off) % (2 * math.pi),
                         surge_mps=SPEC.speed)
    queue = PathQueue(LosParams())
    queue.receive(FollowPath(t_s=0.0, path=Route(path_id="p", points=points,
                                                 speed_mps=SPEC.speed)))
    vehicle, navs, sent = Vehicle(SPEC, start), [], []
    t = 0.0
    while queue.done == [] and t < 600:
        nav = nav_of(t, vehicle.state, (0.0, 0.0) if measured else None, speed_scale)
        sp = queue.step(t, nav, "test", in_control=True).setpoint
        navs.append(nav)
        sent.append((sp.heading_rad, sp.depth_m, sp.surge_mps))
        vehicle.step(Command(sp.heading_rad, sp.depth_m, sp.surge_mps), NAV_PERIOD_S)
        t = round(t + NAV_PERIOD_S, 9)
    assert queue.water.north_mps == 0.0 and queue.water.east_mps == 0.0
    alone = law_alone(points, navs)
    assert [(h, d) for h, d, _ in sent] == [(h, d) for h, d, _ in alone]  # ==, not approx
    assert all(s == SPEC.speed for *_, s in sent)


@given(heading=st.floats(0, 2 * math.pi), crab=st.floats(-CRAB_THRESHOLD_RAD * 0.99,
                                                         CRAB_THRESHOLD_RAD * 0.99),
       speed=st.floats(0.0, 3.0))
def test_a_crab_below_the_threshold_teaches_no_current(heading, crab, speed):
    water = CurrentEstimate()
    for k in range(20):
        water.update(NavState(t_s=k * 0.1, north_m=0, east_m=0, depth_m=5, heading_rad=heading,
                              surge_mps=speed, depth_rate_mps=0,
                              velocity_north_mps=speed * math.cos(heading + crab),
                              velocity_east_mps=speed * math.sin(heading + crab)))
    assert (water.north_mps, water.east_mps) == (0.0, 0.0)
    assert water.crab_rad(heading, speed) == 0.0


# -- the current's estimate ------------------------------------------------------------------

@given(cn=st.floats(-0.5, 0.5), ce=st.floats(-0.5, 0.5), surge=st.floats(0.8, 2.0),
       heading=st.floats(0, 2 * math.pi))
def test_the_estimate_learns_the_current_across_each_heading_and_crabs_to_cancel_it(
        cn, ce, surge, heading):
    # A current the vehicle can steer across: below 80 % of its speed, as a scenario's must be
    # (beyond it the crab is capped, and the course cannot be made good).
    assume(math.hypot(cn, ce) < 0.8 * surge)
    water = CurrentEstimate()
    # circling at a turn's rate: a heading teaches the current's part across it only, every
    # heading in turn teaches it all
    for k in range(3000):
        h = (heading + 0.1 * k * 0.1) % (2 * math.pi)
        water.update(NavState(t_s=k * 0.1, north_m=0, east_m=0, depth_m=5, heading_rad=h,
                              surge_mps=surge, depth_rate_mps=0,
                              velocity_north_mps=surge * math.cos(h) + cn,
                              velocity_east_mps=surge * math.sin(h) + ce))
    side = math.sin(CRAB_THRESHOLD_RAD) * surge  # what the threshold may leave unlearned
    assert math.hypot(water.north_mps - cn, water.east_mps - ce) < 2 * side + 1e-3
    # the crab it asks for makes good the course: surge along the heading plus the current
    course = heading + 0.4
    psi = course - water.crab_rad(course, surge)
    vn, ve = surge * math.cos(psi) + cn, surge * math.sin(psi) + ce
    across = -vn * math.sin(course) + ve * math.cos(course)
    assert abs(across) < 2 * side + 1e-3


# -- holding paths in a current --------------------------------------------------------------
#
# The bounds. With the current known, the crab makes the course over ground the law's, so on
# a straight path the vehicle converges as in still water (the cross part of the current is
# learned at the first fix). What is not known at once is the part along the path: while the
# heading swings by d during the approach, it leaks into the estimate's cross part by
# c sin d (0.5 m/s * sin 0.34 = 0.17 m/s at most, for the crab's own swing), for about the
# estimate's 10 s, a sideways drift the law takes back over its lookahead. The approach from
# 20 m off is still settling after 200 s (the integral's overshoot, which leaves about
# 0.5 m in still water then); the two together stay under 1.5 m.
#
# On an arc of radius R the ground speed U runs from u - c to u + c; downstream the course
# turns at U / R but the heading at (u + c)^2 / (u R) (a heading swing moves the course by
# only u / (u + c) of it): 0.044 rad/s for u = 1.5, c = 0.5, R = 60 m. The vehicle's heading
# loop, a proportional one of about 0.6 1/s with a 0.7 s lag, trails a turn at that rate by
# 0.044 / 0.6 + 0.044 * 0.7 = 0.10 rad, which the law balances with a cross-track of
# lookahead * tan(0.10) = 25 * 0.10 = 2.6 m, less what the integral and the crab's
# feedforward take: under 3 m. (A 15 m turn downstream in 0.5 m/s is past what the vehicle
# can fly over ground, 15 * (2.0 / 1.5)^2 = 27 m at the least, so no law holds it.)
# Without the compensation the integral must hold the whole crab, asin(c / u) = 0.34 rad at
# 0.5 m/s, and it lags the changing crab round a turn: the error is several metres.

SETTLE_S = 60.0
TURN_BOUND_M = 3.0
LINE_BOUND_M = 1.5
LINE_SETTLE_S = 200.0  # an approach from 20 m off, the integral's overshoot taken back


def current_of(speed_mps: float, toward_rad: float) -> tuple[float, float]:
    return (speed_mps * math.cos(toward_rad), speed_mps * math.sin(toward_rad))


@examples(8)
@given(speed=st.floats(0.0, 0.5), toward=st.floats(0, 2 * math.pi),
       path_heading=st.floats(0, 2 * math.pi), offset_m=st.floats(-20, 20))
def test_a_straight_path_is_held_in_a_current_at_any_angle(speed, toward, path_heading,
                                                          offset_m):
    h = path_heading
    start = VehicleState(-offset_m * math.sin(h), offset_m * math.cos(h), DEPTH_M, h,
                         surge_mps=SPEC.speed)
    current = current_of(speed, toward)
    cross, setpoints, _ = fly(line(700.0, h), current, start=start)
    worst, _ = stats(cross, LINE_SETTLE_S)
    assert worst < LINE_BOUND_M
    crab_max = math.asin(speed / SPEC.speed)
    # settled, the heading is off the path by the crab the current asks for, no more (a
    # little margin for the law's own correction)
    heads = np.array([s.heading_rad for s in setpoints[int(LINE_SETTLE_S / NAV_PERIOD_S):]])
    off = np.abs((heads - h + math.pi) % (2 * math.pi) - math.pi)
    assert off.max() < crab_max + 0.05


@examples(8)
@given(speed=st.floats(0.0, 0.5), toward=st.floats(0, 2 * math.pi))
def test_an_arc_is_held_in_a_current_at_any_angle(speed, toward):
    cross, setpoints, _ = fly(circle_arc(60.0), current_of(speed, toward))
    worst, _ = stats(cross, SETTLE_S)
    assert worst < TURN_BOUND_M
    assert all(s.surge_mps == SPEC.speed for s in setpoints)
    assert all(s.depth_m == DEPTH_M for s in setpoints)  # the vertical profile, unchanged


@pytest.mark.parametrize("speed", [0.3, 0.5])
def test_without_the_compensation_a_cross_current_leaves_a_larger_error(speed):
    # set across the arc's first leg, then along it, then against: every crab in turn
    current = current_of(speed, math.pi / 2)
    with_c, *_ = fly(circle_arc(60.0), current)
    without, *_ = fly(circle_arc(60.0), current, measured=False)
    (w_max, w_rms), (o_max, o_rms) = stats(with_c, SETTLE_S), stats(without, SETTLE_S)
    print(f"{speed} m/s across: with max {w_max:.2f} rms {w_rms:.2f}, "
          f"without max {o_max:.2f} rms {o_rms:.2f}")
    assert w_max < TURN_BOUND_M < o_max
    assert o_rms > 3 * w_rms
