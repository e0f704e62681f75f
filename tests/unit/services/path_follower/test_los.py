"""Integral LOS on the simulated vehicle: convergence on lines and arcs, and currents."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from schemas.scenario import VehicleSpec
from services.path_follower.los import IntegralLos, LosParams
from services.path_follower.path import Polyline
from sim_frontseat.protocol.envelope import Command
from sim_frontseat.vehicle import Vehicle, VehicleState
from tests.helpers.budget import examples

SPEC = VehicleSpec()  # the paper's vehicle: 1.5 m/s, 15 m turns, 0.3 m/s vertical


DEFAULT = LosParams()


def fly(points: np.ndarray, start: VehicleState, current=(0.0, 0.0), params=DEFAULT,
        seconds: float = 2000.0, integral: bool = True):
    """Fly a path with the LOS law at 5 Hz on the vehicle model; cross-track per step."""
    if not integral:
        params = LosParams(**{**params.__dict__, "integral_gain": 0.0, "integral_limit_m": 0.0})
    path = Polyline(points)
    los = IntegralLos(path, params)
    v = Vehicle(SPEC, start, current)
    t, cross, along = 0.0, [], []
    g = los.update(0.0, start.north_m, start.east_m)
    while t < seconds and not g.done:
        for _ in range(2):  # 10 Hz vehicle, 5 Hz guidance
            v.step(Command(g.heading_rad, g.depth_m, SPEC.speed), 0.1)
            t += 0.1
        g = los.update(t, v.state.north_m, v.state.east_m)
        cross.append(g.cross_track_m)
        along.append(g.along_m)
    return np.array(cross), np.array(along), g, v.state


def line(length=2000.0, heading_deg=0.0, depth=10.0):
    h = math.radians(heading_deg)
    s = np.arange(0.0, length, 1.0)
    return np.column_stack([s * math.cos(h), s * math.sin(h), np.full_like(s, depth)])


@examples(12)  # a 1000 s flight at 10 Hz an example, ~0.6 s: tests/helpers/budget.py
@given(offset=st.floats(-60, 60), heading_off=st.floats(-90, 90), path_heading=st.floats(0, 360))
def test_cross_track_converges_on_a_straight_line(offset, heading_off, path_heading):
    h = math.radians(path_heading)
    start = VehicleState(-offset * math.sin(h), offset * math.cos(h), 10.0,
                         (h + math.radians(heading_off)) % (2 * math.pi), surge_mps=1.5)
    cross, along, g, _ = fly(line(1500, path_heading), start)
    assert abs(cross[0] - offset) < 2.0
    assert np.abs(cross[-200:]).max() < 0.5  # the last 80 s: on the line
    assert g.done and along[-1] > 1490


def test_cross_track_converges_on_an_arc():
    r = 60.0  # wider than the 15 m turns
    theta = np.linspace(0, 1.5 * math.pi, 600)
    arc = np.column_stack([r * np.sin(theta), r - r * np.cos(theta), np.full_like(theta, 10)])
    start = VehicleState(-10.0, -8.0, 10.0, 0.3, surge_mps=1.5)
    cross, _, g, _ = fly(arc, start)
    assert g.done
    settled = cross[len(cross) // 3:]
    # on an arc of constant curvature a steady few-decimetre lag is the most LOS leaves
    assert np.abs(settled).max() < 1.0


@pytest.mark.parametrize("current", [(0.0, 0.3), (-0.2, 0.25), (0.25, -0.2)])
def test_the_integral_term_removes_the_steady_offset_of_a_current(current):
    start = VehicleState(0.0, 0.0, 10.0, 0.0, surge_mps=1.5)
    plain, *_ = fly(line(3000), start, current=current, integral=False)
    with_i, *_ = fly(line(3000), start, current=current)
    steady_plain = np.median(plain[-300:])
    steady_i = np.median(with_i[-300:])
    # plain LOS settles where its correction balances the cross current: a clear offset
    assert abs(steady_plain) > 2.0
    assert abs(steady_i) < 0.3
    assert np.abs(with_i[-300:]).max() < 0.6


def test_projection_does_not_short_cut_a_u_turn():
    # out 200 m, a 20 m wide turn, back 200 m: the return leg passes 40 m from the outbound
    out = line(200)
    theta = np.linspace(0, math.pi, 80)
    turn = np.column_stack([200 + 20 * np.sin(theta), 20 - 20 * np.cos(theta),
                            np.full_like(theta, 10)])
    back = np.column_stack([np.arange(200, 0, -1.0), np.full(200, 40.0), np.full(200, 10.0)])
    path = Polyline(np.vstack([out, turn, back]))
    los = IntegralLos(path)
    g = los.update(0.0, 150.0, 19.0)  # nearer the return leg, but early on
    assert g.along_m < 160
    assert g.cross_track_m == pytest.approx(19.0, abs=0.5)
