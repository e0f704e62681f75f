"""DUNE's navigation into the scenario's frame and our setpoints into DUNE's references."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dune_frontseat.survey_plan import waypoints
from dune_frontseat.translate import Fix, FixClock, local_frame, nav_state, reference
from schemas.geodesy import LocalFrame
from schemas.nav import Setpoint
from schemas.scenario import Scenario
from sim_frontseat.protocol.survey import survey_legs

metres = st.floats(-2000.0, 2000.0)


def fix_at(frame: LocalFrame, north: float, east: float, dx: float, dy: float,
           **kw) -> Fix:
    """A fix as DUNE gives it for a vehicle at `north`, `east`: a reference point some `dx`,
    `dy` south-west of it, and the vehicle's offset on that point's own tangent plane."""
    here = frame.to_geodetic(north, east)
    ref = LocalFrame(*here)
    ref = LocalFrame(*ref.to_geodetic(-dx, -dy))
    x, y = ref.to_local(*here)
    return Fix(lat_rad=ref.lat_rad, lon_rad=ref.lon_rad, x_m=x, y_m=y,
               depth_m=kw.get("depth", 5.0), psi_rad=kw.get("psi", 0.3), u_mps=1.5,
               vz_mps=0.1, r_rps=0.0)


@given(north=metres, east=metres, dx=metres, dy=metres, psi=st.floats(-7.0, 7.0))
def test_a_fix_lands_where_the_vehicle_is_whatever_its_reference_point(north, east, dx, dy,
                                                                        psi):
    sc = Scenario.model_validate({"origin": [41.185, -8.7062]})
    frame = local_frame(sc, fix_at(LocalFrame.from_degrees(0.0, 0.0), 0, 0, 0, 0))
    nav = nav_state(fix_at(frame, north, east, dx, dy, psi=psi), 12.0, frame, 7.5)
    assert nav.north_m == pytest.approx(north, abs=1e-3)
    assert nav.east_m == pytest.approx(east, abs=1e-3)
    assert 0.0 <= nav.heading_rad < 2 * math.pi
    assert math.cos(nav.heading_rad) == pytest.approx(math.cos(psi), abs=1e-9)
    assert (nav.t_s, nav.depth_m, nav.altitude_m, nav.depth_rate_mps) == (12.0, 5.0, 7.5, 0.1)


@given(start_n=metres, start_e=metres)
def test_without_an_origin_dunes_start_is_the_scenarios_start(start_n, start_e):
    sc = Scenario.model_validate({"start": [start_n, start_e]})
    dune_start = LocalFrame.from_degrees(41.185, -8.7062)
    first = fix_at(dune_start, 0.0, 0.0, 0.0, 0.0)
    frame = local_frame(sc, first)
    nav = nav_state(first, 0.0, frame, None)
    assert nav.north_m == pytest.approx(start_n, abs=1e-3)
    assert nav.east_m == pytest.approx(start_e, abs=1e-3)


@given(heading=st.floats(0.0, 2 * math.pi), look=st.floats(5.0, 60.0))
def test_a_setpoint_becomes_the_point_ahead_on_its_heading(heading, look):
    frame = LocalFrame.from_degrees(41.185, -8.7062)
    nav = nav_state(fix_at(frame, 100.0, -40.0, 0.0, 0.0), 1.0, frame, None)
    sp = Setpoint(t_s=1.0, heading_rad=heading, depth_m=12.0, surge_mps=1.2)
    ref = reference(nav, sp, frame, look)
    n, e = frame.to_local(ref.lat_rad, ref.lon_rad)
    assert math.hypot(n - nav.north_m, e - nav.east_m) == pytest.approx(look, abs=1e-3)
    bearing = math.atan2(e - nav.east_m, n - nav.north_m)
    assert abs(math.remainder(bearing - heading, 2 * math.pi)) < 1e-4
    assert (ref.depth_m, ref.speed_mps) == (12.0, 1.2)


def test_the_survey_plan_flies_our_own_legs_in_order():
    sc = Scenario.model_validate({"survey": {"skip_lanes": [1]}})
    frame = LocalFrame.from_degrees(41.185, -8.7062)
    points = waypoints(sc, frame)
    legs = survey_legs(sc)
    assert len(points) == len(legs) and points[0].kind == "dive"
    assert [p.kind for p in points] == [leg.kind for leg in legs]
    for p, leg in zip(points, legs, strict=True):
        n, e = frame.to_local(p.lat_rad, p.lon_rad)
        assert math.dist((n, e), leg.end) < 1e-3
        assert (p.depth_m, p.speed_mps) == (sc.survey.depth, sc.vehicle.speed)
    assert len({p.maneuver_id for p in points}) == len(points)  # ids are unique
    assert not any(p.maneuver_id.startswith("lane1.") for p in points)


@given(stamps=st.lists(st.floats(0.05, 0.15), min_size=5, max_size=200),
       delays=st.lists(st.floats(0.0, 3.0), min_size=200, max_size=200),
       start=st.floats(1e9, 2e9))
def test_fixes_read_late_keep_the_times_they_were_made(stamps, delays, start):
    """DUNE stamps each fix; the bridge may read them late, in bursts. Their mission times
    are the stamps' spacing from the first, whatever the delays."""
    clock = FixClock()
    made = start + np.cumsum(stamps)
    lag = np.maximum.accumulate(np.asarray(delays[: len(made)]))  # read in order, later and later
    times = [clock.mission_t(float(m), float(m - made[0] + lag[k]))
             for k, m in enumerate(made)]
    assert np.allclose(np.diff(times), np.diff(made), atol=1e-6)
    assert times[0] == pytest.approx(lag[0], abs=1e-6)  # the first is taken as read
    assert clock.mission_t(-1.0, 42.0) == 42.0  # an unstamped fix: when it came
