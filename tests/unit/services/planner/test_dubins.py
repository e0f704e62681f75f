"""Dubins and Dubins-airplane paths against closed forms, an independent numeric search and
the vehicle's limits, checked on the sampled points with the test's own geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from services.planner.dubins import (
    airplane_length,
    airplane_path,
    planar_candidates,
    planar_candidates_scalar,
    planar_length,
    planar_path,
)
from tests.helpers.budget import examples

R = 15.0
GAMMA = math.asin(0.3 / 1.5)  # the default vehicle: 0.3 m/s up or down at 1.5 m/s


# -- the test's own geometry -----------------------------------------------------------------

def fly(pose, segments, r):
    """Integrate (turn, length) segments from a pose (n, e, heading); turn +1 raises heading."""
    n, e, psi = pose
    for turn, s in segments:
        if turn == 0:
            n, e = n + s * math.cos(psi), e + s * math.sin(psi)
        else:
            psi1 = psi + turn * s / r
            n += (r / turn) * (math.sin(psi1) - math.sin(psi))
            e -= (r / turn) * (math.cos(psi1) - math.cos(psi))
            psi = psi1
    return n, e, psi


def angle_diff(a, b):
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def three_point_radii(xy):
    """Radius of the circle through each three consecutive points (inf where collinear)."""
    a, b, c = xy[:-2], xy[1:-1], xy[2:]
    ab, bc, ac = np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1), np.linalg.norm(
        c - a, axis=1)
    area2 = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore", over="ignore"):
        return np.where(area2 > 1e-12, ab * bc * ac / (2 * area2), np.inf)


def brute_force_planar(q0, q1, r):
    """Shortest of all solutions of the kinematics of the six words, by multi-start
    least squares on the three segment lengths: no tangent geometry involved."""
    best = math.inf
    words = {"LSL": (-1, 0, -1), "RSR": (1, 0, 1), "LSR": (-1, 0, 1), "RSL": (1, 0, -1),
             "RLR": (1, -1, 1), "LRL": (-1, 1, -1)}
    d = math.hypot(q1[0] - q0[0], q1[1] - q0[1])
    arc_starts = [0.5 * r, 2.5 * r, 4.5 * r]
    for turns in words.values():
        mids = [d, 2 * d + 5] if turns[1] == 0 else [3.6 * r, 5.2 * r]
        hi_mid = np.inf if turns[1] == 0 else 2 * math.pi * r
        for t in arc_starts:
            for p in mids:
                for q in arc_starts:
                    def resid(x, turns=turns):
                        n, e, psi = fly(q0, list(zip(turns, x, strict=True)), r)
                        return [n - q1[0], e - q1[1], r * (math.cos(psi) - math.cos(q1[2])),
                                r * (math.sin(psi) - math.sin(q1[2]))]

                    sol = least_squares(resid, [t, p, q], bounds=(
                        [0, 0, 0], [2 * math.pi * r, hi_mid, 2 * math.pi * r]), xtol=1e-14,
                        ftol=1e-14, gtol=1e-14)
                    if np.max(np.abs(sol.fun)) < 1e-7:
                        best = min(best, float(np.sum(sol.x)))
    return best


poses = st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(-math.pi, math.pi))


# -- planar ------------------------------------------------------------------------------------

@pytest.mark.parametrize("q0, q1, expected", [
    ((0, 0, 0), (50, 0, 0), 50.0),  # straight ahead
    ((0, 0, 0), (0, 2 * R, math.pi), math.pi * R),  # a half turn to starboard
    ((0, 0, 0), (0, -2 * R, math.pi), math.pi * R),  # and to port
    ((0, 0, 0), (0, 0, 0), 0.0),
])
def test_planar_closed_forms(q0, q1, expected):
    assert planar_length(q0, q1, R) == pytest.approx(expected, abs=1e-9)
    assert planar_path(q0, q1, R).length_m == pytest.approx(expected, abs=1e-9)


def test_a_half_turn_to_starboard_raises_the_heading():
    """Heading is clockwise from north: a starboard (R) turn from north heads east first."""
    path = planar_path((0, 0, 0), (0, 2 * R, math.pi), R)
    assert path.word.startswith("R")


@examples(6)  # 108 least-squares solves an example, about a second: tests/helpers/budget.py
@given(poses, poses, st.floats(5, 30))
def test_planar_length_matches_an_independent_numeric_search(q0, q1, r):
    assert planar_length(q0, q1, r) == pytest.approx(brute_force_planar(q0, q1, r), abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(poses, poses, st.floats(5, 30))
# Degenerate geometry: the same pose; turning circles that touch (2r apart) or sit in a row
# (4r apart), where rounding must not turn into a spurious loop.
@example((26.0, 26.0, 1.0), (26.0, 26.0, 1.0), 12.128996820624462)
@example((0.0, 0.0, 0.0), (0.0, 4 * R, 0.0), R)
@example((0.0, 0.0, 0.0), (0.0, 6 * R, math.pi), R)
@example((0.0, 0.0, 0.0), (0.0, 4 * R, math.pi), R)
def test_planar_path_ends_at_the_goal_and_every_word_agrees(q0, q1, r):
    path = planar_path(q0, q1, r)
    n, e, psi = fly(q0, path.segments, r)
    assert math.hypot(n - q1[0], e - q1[1]) < 1e-6
    assert angle_diff(psi, q1[2]) < 1e-8
    # Every candidate word that exists also ends at the goal, and none is shorter.
    lengths, segs = planar_candidates(q0, q1, r)
    scalar = planar_candidates_scalar(q0, q1, r)
    words = ["LSL", "RSR", "LSR", "RSL", "RLR", "RLR", "LRL", "LRL"]
    for i, word in enumerate(words):
        if not np.isfinite(lengths[i]):
            assert not math.isfinite(scalar[i][0])
            continue
        assert scalar[i][0] == pytest.approx(lengths[i], abs=1e-9)
        turns = [{"L": -1, "S": 0, "R": 1}[c] for c in word]
        n, e, psi = fly(q0, list(zip(turns, segs[i], strict=True)), r)
        assert math.hypot(n - q1[0], e - q1[1]) < 1e-6
        assert angle_diff(psi, q1[2]) < 1e-8
        assert lengths[i] >= path.length_m - 1e-9


# -- Dubins airplane: closed forms ---------------------------------------------------------------

@pytest.mark.parametrize("dz", [-12.0, 0.0, 7.5, 30.0])
def test_straight_climb_length_is_the_hypotenuse(dz):
    run = 200.0  # 30 m in 200 m is within tan(gamma) = 0.204
    q0, q1 = (0, 0, 40, 0.3), (run * math.cos(0.3), run * math.sin(0.3), 40 + dz, 0.3)
    path = airplane_path(q0, q1, R, GAMMA)
    assert path.case == "low"
    assert path.length_m == pytest.approx(math.sqrt(run**2 + dz**2), abs=1e-9)
    assert float(airplane_length(q0, q1, R, GAMMA)) == pytest.approx(path.length_m, abs=1e-9)


@pytest.mark.parametrize("dz, offset", [(-60.0, 0.0), (80.0, 10.0), (-150.0, 25.0), (45.0, 40.0)])
def test_steep_climb_needs_helices_and_takes_dz_over_sin_gamma(dz, offset):
    q0, q1 = (0, 0, 160, 0.0), (offset, 5.0, 160 + dz, 1.0)
    path = airplane_path(q0, q1, R, GAMMA)
    assert path.case == "high"
    assert path.exact
    assert path.length_m == pytest.approx(abs(dz) / math.sin(GAMMA), rel=1e-9)
    turned = sum(s / radius for k, s, radius in path.segments if k != 0)
    assert turned >= 2 * math.pi  # at least one full helical turn


@pytest.mark.parametrize("dz", [-25.0, 25.0])
def test_medium_climb_fits_exactly_at_gamma_max(dz):
    run = 100.0  # tan(gamma) 100 = 20.4 < 25 < tan(gamma) (100 + 2 pi R) = 39.7
    q0, q1 = (0, 0, 50, 0.0), (run, 0, 50 + dz, 0.0)
    path = airplane_path(q0, q1, R, GAMMA)
    assert path.case == "medium"
    assert path.exact
    assert path.length_m == pytest.approx(abs(dz) / math.sin(GAMMA), rel=1e-9)


def test_extra_length_goes_first_when_rising_and_last_when_diving():
    """Rising (depth decreasing) turns first, diving turns last: the vehicle stays shallow."""
    q0, q1 = (0, 0, 100, 0.0), (0, 300, 100, math.pi / 2)
    up = airplane_path(q0, (*q1[:2], 5, q1[3]), R, GAMMA)
    down = airplane_path(q0, (*q1[:2], 195, q1[3]), R, GAMMA)
    assert up.case == down.case == "high"
    first, last = up.segments[0], down.segments[-1]
    assert first[0] != 0 and first[1] >= 2 * math.pi * first[2]
    assert last[0] != 0 and last[1] >= 2 * math.pi * last[2]


# -- Dubins airplane: every sampled path keeps the limits -----------------------------------------

states = st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(0, 120),
                   st.floats(-math.pi, math.pi))


@st.composite
def separated(draw, min_m=8 * R, max_m=500.0):
    """Two states at least min_m apart in plan."""
    q0 = draw(states)
    dist = draw(st.floats(min_m, max_m))
    bearing = draw(st.floats(-math.pi, math.pi))
    q1 = (q0[0] + dist * math.cos(bearing), q0[1] + dist * math.sin(bearing),
          draw(st.floats(0, 120)), draw(st.floats(-math.pi, math.pi)))
    return q0, q1


def check_sampled(path, q0, q1, r, gamma):
    pts = path.sample(1.0)
    assert np.allclose(pts[0, :3], q0[:3], atol=1e-9)
    assert np.abs(pts[-1, :3] - np.asarray(q1[:3])).max() < 1e-6
    assert angle_diff(pts[-1, 3], q1[3]) < 1e-6
    d = np.diff(pts[:, :3], axis=0)
    seg = np.linalg.norm(d, axis=1)
    assert seg.max() <= 1.0 + 1e-9
    # A chord of a climbing arc is a little shorter than the arc: allow that, no more.
    chord_excess = 1.0 / (1.0 - (1.0 / r) ** 2 / 24.0)
    if seg.min() > 1e-9:
        assert np.max(np.abs(d[:, 2]) / seg) <= math.sin(gamma) * chord_excess + 1e-9
    # The same holds for the path itself: |d depth / ds| is constant.
    assert abs(path.slope) <= math.sin(gamma) + 1e-12
    assert np.min(three_point_radii(pts[:, :2]), initial=np.inf) >= r * (1 - 1e-6)
    # Depth changes linearly with horizontal distance travelled.
    horizontal = np.concatenate([[0], np.cumsum(np.linalg.norm(d[:, :2], axis=1))])
    if horizontal[-1] > 1e-9:
        expected = q0[2] + (q1[2] - q0[2]) * horizontal / horizontal[-1]
        # (Chords: the horizontal distance summed over chords is short by ~ (1/r)^2/24.)
        tol = abs(q1[2] - q0[2]) * (1.0 / r) ** 2 / 12.0 + 1e-6
        assert np.abs(pts[:, 2] - expected).max() < tol


@settings(max_examples=300, deadline=None)
@given(states, states, st.floats(5, 30), st.floats(0.05, 0.5))
def test_every_sampled_path_keeps_the_limits_and_ends_at_the_goal(q0, q1, r, gamma):
    path = airplane_path(q0, q1, r, gamma)
    check_sampled(path, q0, q1, r, gamma)
    bound = float(airplane_length(q0, q1, r, gamma))
    # The closed form is a lower bound on any path; exact fits reach it.
    assert path.length_m >= bound - 1e-6
    if path.exact:
        assert path.length_m == pytest.approx(bound, rel=1e-9, abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(separated())
def test_fits_are_exact_for_well_separated_states(pair):
    """Only close states can leave a gap in the lengths a planar path can have."""
    q0, q1 = pair
    path = airplane_path(q0, q1, R, GAMMA)
    assert path.exact
    check_sampled(path, q0, q1, R, GAMMA)


@settings(max_examples=40, deadline=None)
@given(separated())
def test_length_is_continuous_across_the_low_medium_high_boundaries(pair):
    q0, q1 = ((q[0], q[1], q[3]) for q in pair)
    planar = float(planar_length(q0, q1, R))
    for sign in (-1, 1):
        for boundary, (below, above) in (
            (planar * math.tan(GAMMA), ("low", "medium")),
            ((planar + 2 * math.pi * R) * math.tan(GAMMA), ("medium", "high")),
        ):
            lengths, cases = [], []
            for dz in (boundary - 1e-4, boundary + 1e-4):
                path = airplane_path((*q0[:2], 500.0, q0[2]),
                                     (*q1[:2], 500.0 + sign * dz, q1[2]), R, GAMMA)
                assert path.exact
                lengths.append(path.length_m)
                cases.append(path.case)
            assert cases == [below, above]
            assert abs(lengths[1] - lengths[0]) < 2e-3  # |d length / d dz| <= 1 / sin(gamma)
