"""Geodetic positions to the local frame and back, against the ellipsoid's own radii."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from schemas.geodesy import A_M, E2, LocalFrame, from_ecef, to_ecef

lats = st.floats(-80.0, 80.0)
lons = st.floats(-179.0, 179.0)
offsets = st.floats(-20_000.0, 20_000.0)


@given(lat=lats, lon=lons, north=offsets, east=offsets)
def test_local_and_geodetic_are_inverses(lat, lon, north, east):
    frame = LocalFrame.from_degrees(lat, lon)
    n, e = frame.to_local(*frame.to_geodetic(north, east))
    assert n == pytest.approx(north, abs=1e-6)
    assert e == pytest.approx(east, abs=1e-6)


@given(lat=lats, lon=lons, d=st.floats(1e-7, 1e-5), sign=st.sampled_from([-1.0, 1.0]))
def test_small_steps_match_the_radii_of_curvature(lat, lon, d, sign):
    d *= sign  # 0.6 to 64 m: small beside the Earth, large beside rounding
    # Textbook radii (meridian M, prime vertical N), computed here apart from the module's
    # route through Earth-centred coordinates.
    phi = math.radians(lat)
    w = 1.0 - E2 * math.sin(phi) ** 2
    m = A_M * (1.0 - E2) / w**1.5
    n = A_M / math.sqrt(w)
    frame = LocalFrame.from_degrees(lat, lon)
    north, east = frame.to_local(frame.lat_rad + d, frame.lon_rad)
    assert north == pytest.approx(m * d, rel=1e-4) and abs(east) < 1e-5
    north, east = frame.to_local(frame.lat_rad, frame.lon_rad + d)
    assert east == pytest.approx(n * math.cos(phi) * d, rel=1e-4)
    # A parallel curves towards the pole away from the plane's east axis: second order.
    assert abs(north) < 1e-5 + 1e-6 * east**2


@pytest.mark.parametrize("lat, metres", [(0.0, 110_574), (45.0, 111_132), (75.0, 111_618)])
def test_a_degree_of_latitude_is_as_long_as_published(lat, metres):
    # WGS84's length of one degree of latitude, centred on `lat` (published to the metre).
    frame = LocalFrame.from_degrees(lat, 0.0)
    half = math.radians(0.5)
    south = frame.to_local(frame.lat_rad - half, 0.0)[0]
    north = frame.to_local(frame.lat_rad + half, 0.0)[0]
    # The tangent plane shortens the degree's arc to its chord: 111 km * (1 - cos 0.5 deg).
    assert north - south == pytest.approx(metres * math.sin(half) / half, abs=2.0)


@given(lat=lats, lon=lons, h=st.floats(-100.0, 1000.0))
def test_earth_centred_coordinates_round_trip(lat, lon, h):
    back = from_ecef(*to_ecef(math.radians(lat), math.radians(lon), h))
    assert back[0] == pytest.approx(math.radians(lat), abs=1e-11)
    assert back[1] == pytest.approx(math.radians(lon), abs=1e-11)
    assert back[2] == pytest.approx(h, abs=1e-5)
