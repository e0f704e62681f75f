"""The follower's own hold: in control with nothing to fly, it circles, safely, and says so."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from structlog.testing import capture_logs

from schemas.nav import NavState
from schemas.planning import FollowPath, Route
from services.path_follower.hold import ALTITUDE_MARGIN_M, HoldParams, OwnHold
from services.path_follower.los import LosParams
from services.path_follower.queue import PathQueue


def nav(t=0.0, n=0.0, e=0.0, depth=10.0, heading=0.0, altitude=20.0) -> NavState:
    return NavState(t_s=t, north_m=n, east_m=e, depth_m=depth, altitude_m=altitude,
                    heading_rad=heading, surge_mps=1.5, depth_rate_mps=0.0)


@settings(max_examples=25, deadline=None)
@given(heading=st.floats(0, 2 * math.pi), radius=st.floats(25.0, 60.0),
       n=st.floats(-500, 500), e=st.floats(-500, 500),
       off=st.tuples(st.floats(-80, 80), st.floats(-80, 80)))
def test_the_hold_settles_on_its_circle(heading, radius, n, e, off):
    """A vehicle turning at most 1.5 m/s over 15 m (0.1 rad/s), from on the circle or off it
    (navigation moved on since the hold began), ends up on the circle."""
    hold = OwnHold(nav(n=n, e=e, heading=heading), HoldParams(radius_m=radius))
    x, y, psi, speed, dt = n + off[0], e + off[1], heading, 1.5, 0.5
    dist = []
    for k in range(int(3 * 2 * math.pi * radius / speed / dt)):
        want, _ = hold.command(nav(t=k * dt, n=x, e=y, heading=psi))
        err = (want - psi + math.pi) % (2 * math.pi) - math.pi
        psi += max(-0.1 * dt, min(0.1 * dt, err))
        x, y = x + speed * dt * math.cos(psi), y + speed * dt * math.sin(psi)
        dist.append(math.dist((x, y), hold.center))
    last_lap = np.array(dist[-int(2 * math.pi * radius / speed / dt):])
    assert np.abs(last_lap - radius).max() < 0.1 * radius


@given(depth=st.floats(1.0, 80.0), altitude=st.floats(0.0, 60.0),
       min_alt=st.floats(1.0, 10.0))
def test_the_hold_never_asks_to_go_below_the_altitude_floor(depth, altitude, min_alt):
    hold = OwnHold(nav(depth=depth, altitude=30.0), HoldParams(min_altitude_m=min_alt))
    _, want = hold.command(nav(depth=depth, altitude=altitude))
    seabed = depth + altitude
    assert 0.0 <= want <= depth
    assert want <= max(seabed - min_alt - ALTITUDE_MARGIN_M, 0.0) + 1e-9


def path(path_id: str) -> FollowPath:
    pts = np.array([[0, 0, 5], [0, 100, 5]], float)
    return FollowPath(t_s=0.0, path=Route(path_id=path_id, points=pts, speed_mps=1.5),
                      mode="append")


def test_in_control_with_nothing_to_fly_it_holds_and_says_so_once():
    q = PathQueue(LosParams())
    with capture_logs() as logs:
        steps = [q.step(0.1 * k, nav(t=0.1 * k), "follower", in_control=True, surge_mps=1.2)
                 for k in range(5)]
    assert all(s.setpoint is not None for s in steps)
    assert [s.setpoint.nav_t_s for s in steps] == [0.1 * k for k in range(5)]
    assert all(s.setpoint.surge_mps == 1.2 for s in steps)
    held = [r for r in logs if r["event"] == "own_hold"]
    assert len(held) == 1 and held[0]["reason"] == "nothing to fly yet"
    assert steps[0].progress.holding


def test_a_path_ends_the_hold_and_a_dry_queue_starts_another():
    q = PathQueue(LosParams())
    q.step(0.0, nav(), "f", in_control=True)
    q.receive(path("a"))
    with capture_logs() as logs:
        s = q.step(0.1, nav(t=0.1), "f", in_control=True)
    assert q.hold is None and s.setpoint is not None
    assert [r["event"] for r in logs] == ["own_hold_ended"]
    q.finish()
    with capture_logs() as logs:
        q.step(0.2, nav(t=0.2), "f", in_control=True)
    assert [r["reason"] for r in logs if r["event"] == "own_hold"] == ["queue ran dry"]
    assert q.holds == 2


def test_without_control_it_sends_nothing_even_with_a_path():
    q = PathQueue(LosParams())
    q.receive(path("a"))
    s = q.step(0.0, nav(), "f", in_control=False)
    assert s.setpoint is None
    # Control unknown (no frontseat status heard): a path is flown, nothing is held.
    assert q.step(0.1, nav(t=0.1), "f").setpoint is not None
    q.finish()
    assert q.step(0.2, nav(t=0.2), "f").setpoint is None


def test_at_the_handover_it_goes_straight_on_first_then_circles():
    params = HoldParams(radius_m=30.0, straight_s=20.0)
    hold = OwnHold(nav(t=100.0, heading=1.0), params, straight=True)
    for t in (100.0, 110.0, 119.9):
        assert hold.command(nav(t=t, n=5.0, e=9.0, heading=1.3))[0] == 1.0
    # Then a circle from where the straight leg ended, to starboard of it.
    here = nav(t=120.0, n=40.0, e=60.0, heading=1.0)
    hold.command(here)
    assert math.dist(hold.center, (40.0, 60.0)) == pytest.approx(30.0)
    assert hold.center == pytest.approx((40.0 - 30.0 * math.sin(1.0), 60.0 + 30.0 * math.cos(1.0)))


def test_the_queue_running_dry_circles_at_once_and_the_handover_goes_straight():
    q = PathQueue(LosParams())
    first = q.step(0.0, nav(heading=0.7), "f", in_control=True)
    assert first.setpoint.heading_rad == 0.7  # nothing flown yet: straight on
    q.receive(path("a"))
    q.step(0.1, nav(t=0.1), "f", in_control=True)
    q.finish()
    q.step(0.2, nav(t=0.2, heading=0.7), "f", in_control=True)
    # A circle at once (tangent where the vehicle is): from a point across it, it heads back.
    assert math.dist(q.hold.center, (0.0, 0.0)) == pytest.approx(q.hold_params.radius_m)
    across = (2 * q.hold.center[0], 2 * q.hold.center[1])
    later = q.step(0.3, nav(t=0.3, n=across[0], e=across[1], heading=0.7), "f", in_control=True)
    assert abs((later.setpoint.heading_rad - (0.7 + math.pi) + math.pi) % (2 * math.pi)
               - math.pi) < 0.2
