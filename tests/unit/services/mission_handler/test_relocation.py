"""Targets found again (relocation.py), on their own: a sighting line before each pass when
the navigation drifts, the pass moved to where the target is seen, the drift estimate aiming
what is still to fly."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.detection import Relocation
from schemas.mission import MissionCheckpoint
from services.mission_handler.actions import AskRelocate, Now, Outbox, PublishDrift
from services.mission_handler.params import HandlerParams
from services.mission_handler.relocation import Relocations
from services.mission_handler.subareas import subareas, swath_width_m
from services.mission_handler.tour import Tour
from tests.unit.services.mission_handler.test_mission_core import SPEC, Quiet, nav, report

pytestmark = pytest.mark.unit


def made(sigma: float | None = 4.0, relocate: bool = True, targets: int = 1, gaps: int = 1):
    state = MissionCheckpoint()
    state.detection = report(targets=targets, gaps=gaps)
    state.subareas = [s.as_state() for s in subareas(state.detection.targets,
                                                  state.detection.gaps, SPEC, None)]
    out = Outbox(state)
    r = Relocations(HandlerParams(mission=SPEC, relocate=relocate), state, out, Quiet())
    r.begin(nav().model_copy(update={"position_sigma_m": sigma}))
    r.add_sightings(here=(0.0, 0.0))
    return r, state, out


def now(t: float = 1000.0, sigma: float = 4.0) -> Now:
    return Now(t_s=t, nav=nav(t=t).model_copy(update={"position_sigma_m": sigma}))


@pytest.mark.parametrize("sigma", [None, 0.0, 0.2])
def test_a_navigation_that_states_little_or_nothing_flies_the_passes_as_the_survey_saw_them(
        sigma):
    r, state, _ = made(sigma)
    assert not r.on
    assert [s.kind for s in state.subareas] == ["inspect", "fill"]
    assert not any(s.awaits_sighting for s in state.subareas)


def test_turned_off_it_sights_nothing_however_the_navigation_drifts():
    r, state, _ = made(20.0, relocate=False)
    assert not r.on and [s.kind for s in state.subareas] == ["inspect", "fill"]


def test_each_pass_gets_a_sighting_before_it_that_keeps_the_target_well_inside_the_swath():
    _, state, _ = made(targets=2)
    kinds = [(s.kind, s.ref_id) for s in state.subareas]
    assert kinds[:4] == [("sight", 0), ("inspect", 0), ("sight", 1), ("inspect", 1)]
    for sight, passing in zip(state.subareas[0:4:2], state.subareas[1:4:2], strict=True):
        assert passing.awaits_sighting and not sight.awaits_sighting
        target = next(t for t in state.detection.targets if t.id == sight.ref_id)
        (a, b), = sight.lines
        (p, q), = passing.lines
        # At the pass's depth, the other way along it.
        assert a[2] == pytest.approx(p[2]) and b[2] == pytest.approx(q[2])
        ab, pq = np.subtract(b[:2], a[:2]), np.subtract(q[:2], p[:2])
        assert ab @ pq < 0 and abs(ab[0] * pq[1] - ab[1] * pq[0]) < 1e-6 * np.hypot(*ab) * \
            np.hypot(*pq)
        # Abeam of the target somewhere along it, inside half the swath there, not over it.
        line = shapely.LineString([a[:2], b[:2]])
        off = line.distance(shapely.Point(target.center_m))
        altitude = target.size_m[2] + SPEC.inspection.target_clearance
        assert 0.2 * swath_width_m(altitude, SPEC.multibeam.swath) / 2 < off
        assert off < 0.6 * swath_width_m(altitude, SPEC.multibeam.swath) / 2


def test_the_pass_waits_until_its_sighting_is_flown_then_asks_where_the_target_is_now():
    r, state, out = made()
    sight, passing = state.subareas[0], state.subareas[1]
    assert r.waiting(passing, now())
    assert not [a for a in out.take() if isinstance(a, AskRelocate)]
    sight.status = "done"
    assert r.waiting(passing, now(1100.0))
    asks = [a.request for a in out.take() if isinstance(a, AskRelocate)]
    assert len(asks) == 1
    req = asks[0]
    assert req.target_id == passing.ref_id
    assert req.expected_m == state.detection.targets[0].center_m
    assert req.search_radius_m >= 3 * 4.0  # three of the navigation's sigmas
    assert req.since_t_s < 1100.0 - math.dist(*[p[:2] for p in sight.lines[0]]) / 1.5
    # Asked once, not at every look.
    assert r.waiting(passing, now(1101.0))
    assert not [a for a in out.take() if isinstance(a, AskRelocate)]


@settings(max_examples=40, deadline=None)
@given(dn=st.floats(-8, 8), de=st.floats(-8, 8))
def test_a_target_seen_again_moves_its_pass_onto_it_and_the_drift_toward_the_shift(dn, de):
    r, state, out = made()
    sight, passing = state.subareas[0], state.subareas[1]
    sight.status = "done"
    r.waiting(passing, now())
    out.take()
    c = state.detection.targets[0].center_m
    seen = (c[0] + dn, c[1] + de)
    was = np.array(passing.lines[0])
    r.answered(0, Relocation(t_s=1000.0, target_id=0, seen=True, center_m=seen, points=400),
               "", now())
    assert not r.waiting(passing, now())
    (a, b), = passing.lines
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    assert math.dist(mid, seen) < 1e-6
    # The same way, the same length, at the same depth: only moved.
    np.testing.assert_allclose(np.array(passing.lines[0]) - was, [[dn, de, 0], [dn, de, 0]],
                               atol=1e-6)
    d = state.drift
    assert d.updates == 1 and d.relocations[-1].seen
    assert math.dist(d.shift_m, (dn, de)) < 0.05 * math.hypot(dn, de) + 1e-6
    assert [a for a in out.take() if isinstance(a, PublishDrift)]


def test_a_target_not_seen_again_is_flown_where_the_drift_estimate_puts_it_and_says_so():
    r, state, _ = made(targets=2)
    s0, p0, s1, p1 = state.subareas[:4]
    s0.status = "done"
    r.waiting(p0, now())
    c0 = state.detection.targets[0].center_m
    r.answered(0, Relocation(t_s=1000.0, target_id=0, seen=True,
                             center_m=(c0[0] + 5.0, c0[1] - 3.0), points=300), "", now())
    s1.status = "done"
    r.waiting(p1, now(1200.0))
    r.answered(1, Relocation(t_s=1200.0, target_id=1, seen=False, reason="no box"), "",
               now(1200.0))
    c1 = state.detection.targets[1].center_m
    (a, b), = p1.lines
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    shift = state.drift.shift_m
    assert math.dist(mid, (c1[0] + shift[0], c1[1] + shift[1])) < 1e-6
    outcome = state.drift.relocations[-1]
    assert not outcome.seen and outcome.reason == "no box"


def test_fill_lanes_are_moved_by_the_drift_and_widened_by_what_it_may_still_be_off_by():
    r, state, _ = made(sigma=4.0)
    fill = state.subareas[-1]
    before = [np.array(line) for line in fill.lines]
    state.drift.shift_m = (0.0, 6.0)  # the gap is really 6 m east of where the survey saw it
    r.aim(fill, None)
    gap = state.detection.gaps[0]
    east = [p[1] for line in fill.lines for p in line]
    lo, hi = min(g[1] for g in gap.polygon_m), max(g[1] for g in gap.polygon_m)
    # The lanes' swaths (at the survey's shallowest assumption) reach past both moved edges by
    # at least the widening.
    half = swath_width_m(SPEC.vehicle.min_altitude, SPEC.multibeam.swath) / 2
    widen = 2.0 * math.sqrt(state.drift.variance_m2)
    assert min(east) - half <= lo + 6.0 - widen + 1e-6
    assert max(east) + half >= hi + 6.0 + widen - 1e-6
    assert fill.shift_m == (0.0, 6.0)
    assert any(not np.allclose(b, np.array(a)) for a, b in zip(fill.lines, before, strict=True))


def test_a_box_seen_shorter_than_the_survey_found_moves_the_pass_only_across_its_axis():
    """One line beside a long object may see less of its length; its centre then says nothing
    of the object's place along its axis, and only the part across it is taken."""
    r, state, _ = made()
    sight, passing = state.subareas[0], state.subareas[1]
    sight.status = "done"
    r.waiting(passing, now())
    target = state.detection.targets[0]
    u = np.array([math.cos(target.yaw_rad), math.sin(target.yaw_rad)])
    v = np.array([-u[1], u[0]])
    seen = np.array(target.center_m) + 4.0 * u + 1.5 * v  # 4 m along, 1.5 m across
    short = (target.size_m[0] - 6.0, target.size_m[1], target.size_m[2])
    r.answered(0, Relocation(t_s=1000.0, target_id=0, seen=True, center_m=tuple(seen),
                             size_m=short, points=300), "", now())
    shift = np.array(state.drift.relocations[-1].shift_m)
    assert abs(shift @ v - 1.5) < 1e-9 and abs(shift @ u) < 1e-9
    (a, b), = passing.lines
    mid = (np.array(a[:2]) + np.array(b[:2])) / 2
    np.testing.assert_allclose(mid, np.array(target.center_m) + 1.5 * v, atol=1e-9)


def test_a_whole_target_passed_again_is_sighted_first_and_its_sighting_measures_no_drift():
    """Its pass, flown over a piece, ran off the whole seen later: the whole gets a pass of its
    own, sighted first (aimed once by the drift, not twice), made over what the sighting saw;
    that box mixes soundings the drift estimate filed, so the drift is left as it was."""
    r, state, out = made()
    sight, passing = state.subareas[0], state.subareas[1]
    sight.status = "done"
    r.waiting(passing, now())
    piece = state.detection.targets[0]
    r.answered(0, Relocation(t_s=1000.0, target_id=0, seen=True,
                             center_m=(piece.center_m[0] + 2.0, piece.center_m[1] - 1.0),
                             points=300), "", now())
    passing.status = "done"
    out.take()
    drift = (state.drift.shift_m, state.drift.updates)
    assert passing.shift_m == pytest.approx((2.0, -1.0))  # the frame its line is in
    u = np.array([math.cos(piece.yaw_rad), math.sin(piece.yaw_rad)])
    centre = np.array(piece.center_m) + 6.0 * np.array([-u[1], u[0]])  # 6 m across
    whole = piece.model_copy(update={"center_m": tuple(centre),
                                     "size_m": (piece.size_m[0] + 10, *piece.size_m[1:])})
    tour = Tour(state, SPEC, Quiet())
    again = tour.update(state.detection.model_copy(update={"targets": [whole], "seq": 1}),
                        begun=None)
    assert [s.label for s in again] == ["inspect:0.2"]
    r.again(again, here=(0.0, 0.0))
    labels = [s.label for s in state.subareas]
    k = labels.index("inspect:0.2")
    assert labels[k - 1] == "sight:0.2" and again[0].awaits_sighting
    second = state.subareas[k - 1]
    before = np.array(second.lines[0])
    r.aim(second, None)
    np.testing.assert_allclose(np.array(second.lines[0]) - before,
                               [[*drift[0], 0], [*drift[0], 0]], atol=1e-9)
    second.status = "done"
    assert r.waiting(again[0], now(1400.0))
    (ask,) = [a.request for a in out.take() if isinstance(a, AskRelocate)]
    assert ask.expected_m == pytest.approx(tuple(centre + np.array(drift[0])))
    seen = (centre[0] + drift[0][0] + 0.7, centre[1] + drift[0][1] - 0.4)
    r.answered(0, Relocation(t_s=1400.0, target_id=0, seen=True, center_m=seen, points=900),
               "", now(1400.0))
    (a, b), = again[0].lines
    assert math.dist(((a[0] + b[0]) / 2, (a[1] + b[1]) / 2), seen) < 1e-6
    assert (state.drift.shift_m, state.drift.updates) == drift
    assert state.drift.relocations[-1].shift_m is None
    assert tour.update(state.detection.model_copy(update={"seq": 2}), begun=None) == []
