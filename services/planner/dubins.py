"""Dubins paths for a forward-only vehicle: planar paths (all six words, exact lengths) and 3D
"Dubins airplane" paths that also change depth no steeper than gamma_max (Chitsaz & LaValle
2007; Owen, Beard & McLain 2014). North-east-depth metres; heading radians, clockwise from north.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

TWO_PI = 2.0 * math.pi
# Arcs within this of a full turn are treated as no turn: a rounding error must not become a loop.
_ARC_EPS = 1e-9
# Circles whose centres are 2r apart to within this (relative, squared) touch.
_TOUCH_EPS = 1e-10
# Required and achieved horizontal lengths of medium/high paths agree to this (m).
_FIT_TOL_M = 1e-6

# Turn signs: +1 starboard (heading increases), -1 port, 0 straight. A candidate is a word with
# its turns; the two CCC words each have two middle circles (both tried).
WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
_TURN = {"L": -1, "S": 0, "R": 1}
_CANDIDATES: tuple[tuple[str, int], ...] = (
    ("LSL", 0), ("RSR", 0), ("LSR", 0), ("RSL", 0),
    ("RLR", 1), ("RLR", -1), ("LRL", 1), ("LRL", -1),
)


def wrap_2pi(angle: np.ndarray | float) -> np.ndarray:
    """An angle in [0, 2 pi), with values a hair below 2 pi taken as 0."""
    a = np.mod(angle, TWO_PI)
    return np.where(a > TWO_PI - _ARC_EPS, 0.0, a)


def _centre(n, e, psi, turn, r):
    """Centre of the turning circle of a pose: to starboard for turn +1, to port for -1."""
    return n - turn * r * np.sin(psi), e + turn * r * np.cos(psi)


# The geometry, written once per candidate below (vectorised) and again for one pair of poses
# (plain floats, about twenty times faster than numpy on scalars). With c(k) the centre of the
# turning circle for turn k:
#   k S k (outer tangent): the straight is parallel to c1 -> c2, as long as it.
#   k S -k (inner tangent): in the straight's frame c2 - c1 = (L, -2 k r), so L = sqrt(D^2 -
#     4 r^2) and the straight's heading is heading(c1 -> c2) + atan2(2 k r, L).
#   k -k k: the middle circle's centre is 2r from both outer centres, at
#     heading(c1 -> c3) +- acos(D / 4r); on a circle turning k, at the point in direction phi
#     from its centre, the heading is phi + k pi/2.
# Arc lengths are r * wrap_2pi(k * (heading out - heading in)).


def planar_candidates(q0, q1, r) -> tuple[np.ndarray, np.ndarray]:
    """Every candidate path between planar poses (n, e, heading), broadcast over arrays.

    Returns lengths (..., 8) (inf where a word does not exist) and segment lengths (..., 8, 3),
    in the order of `_CANDIDATES`.
    """
    n0, e0, p0 = (np.asarray(x, float) for x in q0)
    n1, e1, p1 = (np.asarray(x, float) for x in q1)
    r = np.asarray(r, float)
    shape = np.broadcast_shapes(n0.shape, e0.shape, p0.shape, n1.shape, e1.shape, p1.shape,
                                r.shape)
    rs0, rc0, rs1, rc1 = r * np.sin(p0), r * np.cos(p0), r * np.sin(p1), r * np.cos(p1)
    # Centres: index 0 for port (k = -1), 1 for starboard (k = +1).
    c0 = ((n0 + rs0, e0 - rc0), (n0 - rs0, e0 + rc0))
    c1 = ((n1 + rs1, e1 - rc1), (n1 - rs1, e1 + rc1))
    seg = np.zeros((*shape, 8, 3))
    ok = np.ones((*shape, 8), dtype=bool)
    for idx, (word, side) in enumerate(_CANDIDATES):
        k1, k3 = _TURN[word[0]], _TURN[word[2]]
        a, b = c0[(k1 + 1) // 2], c1[(k3 + 1) // 2]
        vn, ve = b[0] - a[0], b[1] - a[1]
        dist = np.hypot(vn, ve)
        theta = np.arctan2(ve, vn)
        if side == 0 and k1 == k3:
            psi_s = np.where(dist < 1e-12, p0, theta)
            seg[..., idx, 0] = r * wrap_2pi(k1 * (psi_s - p0))
            seg[..., idx, 1] = dist
            seg[..., idx, 2] = r * wrap_2pi(k3 * (p1 - psi_s))
        elif side == 0:
            sq = dist * dist - 4.0 * r * r
            # Touching circles: a rounding error must not become a sqrt-sized straight.
            sq = np.where(np.abs(sq) <= _TOUCH_EPS * r * r, 0.0, sq)
            ok[..., idx] = sq >= 0.0
            straight = np.sqrt(np.maximum(sq, 0.0))
            psi_s = theta + np.arctan2(2.0 * k1 * r, straight)
            seg[..., idx, 0] = r * wrap_2pi(k1 * (psi_s - p0))
            seg[..., idx, 1] = straight
            seg[..., idx, 2] = r * wrap_2pi(k3 * (p1 - psi_s))
        else:
            ok[..., idx] = dist <= 4.0 * r
            ratio = dist / (4.0 * r)
            # Circles in a row: acos near 1 would turn rounding into an angle (sqrt-sized).
            phi = theta + side * np.arccos(np.where(ratio > 1.0 - _TOUCH_EPS, 1.0, ratio))
            mn, me = a[0] + 2.0 * r * np.cos(phi), a[1] + 2.0 * r * np.sin(phi)
            psi_a = phi + k1 * (math.pi / 2.0)
            psi_b = np.arctan2(b[1] - me, b[0] - mn) - k1 * (math.pi / 2.0)
            seg[..., idx, 0] = r * wrap_2pi(k1 * (psi_a - p0))
            seg[..., idx, 1] = r * wrap_2pi(-k1 * (psi_b - psi_a))
            seg[..., idx, 2] = r * wrap_2pi(k1 * (p1 - psi_b))
    length = np.where(ok, seg.sum(axis=-1), np.inf)
    return length, seg


def planar_length(q0, q1, r) -> np.ndarray:
    """Length of the shortest planar Dubins path, broadcast over arrays of poses."""
    return planar_candidates(q0, q1, r)[0].min(axis=-1)


def _wrap1(a: float) -> float:
    a %= TWO_PI
    return 0.0 if a > TWO_PI - _ARC_EPS else a


def planar_candidates_scalar(q0, q1, r: float) -> list[tuple[float, float, float, float]]:
    """The same as planar_candidates for one pair of poses: (length, seg1, seg2, seg3) each."""
    n0, e0, p0 = (float(x) for x in q0)
    n1, e1, p1 = (float(x) for x in q1)
    r = float(r)
    rs0, rc0, rs1, rc1 = r * math.sin(p0), r * math.cos(p0), r * math.sin(p1), r * math.cos(p1)
    c0 = ((n0 + rs0, e0 - rc0), (n0 - rs0, e0 + rc0))
    c1 = ((n1 + rs1, e1 - rc1), (n1 - rs1, e1 + rc1))
    out = []
    half = math.pi / 2.0
    for word, side in _CANDIDATES:
        k1, k3 = _TURN[word[0]], _TURN[word[2]]
        a, b = c0[(k1 + 1) // 2], c1[(k3 + 1) // 2]
        vn, ve = b[0] - a[0], b[1] - a[1]
        dist = math.hypot(vn, ve)
        theta = math.atan2(ve, vn)
        if side == 0 and k1 == k3:
            psi_s = p0 if dist < 1e-12 else theta
            s = (r * _wrap1(k1 * (psi_s - p0)), dist, r * _wrap1(k3 * (p1 - psi_s)))
        elif side == 0:
            sq = dist * dist - 4.0 * r * r
            if abs(sq) <= _TOUCH_EPS * r * r:
                sq = 0.0
            if sq < 0.0:
                out.append((math.inf, 0.0, 0.0, 0.0))
                continue
            straight = math.sqrt(sq)
            psi_s = theta + math.atan2(2.0 * k1 * r, straight)
            s = (r * _wrap1(k1 * (psi_s - p0)), straight, r * _wrap1(k3 * (p1 - psi_s)))
        else:
            if dist > 4.0 * r:
                out.append((math.inf, 0.0, 0.0, 0.0))
                continue
            ratio = dist / (4.0 * r)
            phi = theta + side * math.acos(1.0 if ratio > 1.0 - _TOUCH_EPS else ratio)
            mn, me = a[0] + 2.0 * r * math.cos(phi), a[1] + 2.0 * r * math.sin(phi)
            psi_a = phi + k1 * half
            psi_b = math.atan2(b[1] - me, b[0] - mn) - k1 * half
            s = (r * _wrap1(k1 * (psi_a - p0)), r * _wrap1(-k1 * (psi_b - psi_a)),
                 r * _wrap1(k1 * (p1 - psi_b)))
        out.append((s[0] + s[1] + s[2], *s))
    return out


def advance(n, e, psi, turn: int, length, r: float):
    """Pose after flying `length` (m, horizontal) on a straight (turn 0) or an arc of radius r."""
    if turn == 0:
        return n + length * np.cos(psi), e + length * np.sin(psi), psi + 0.0 * length
    cn, ce = _centre(n, e, psi, turn, r)
    psi1 = psi + turn * length / r
    # On the circle: position = centre + turn r (sin psi, -cos psi).
    return cn + turn * r * np.sin(psi1), ce - turn * r * np.cos(psi1), psi1


@dataclass(frozen=True)
class PlanarPath:
    """A planar Dubins path: start pose, radius and (turn, length m) segments."""

    start: tuple[float, float, float]
    radius_m: float
    segments: tuple[tuple[int, float], ...]
    word: str = ""

    @property
    def length_m(self) -> float:
        return float(sum(length for _, length in self.segments))


def planar_path(q0, q1, r: float) -> PlanarPath:
    """The shortest planar Dubins path between two poses (n, e, heading)."""
    cands = planar_candidates_scalar(q0, q1, r)
    best = min(range(len(cands)), key=lambda i: cands[i][0])
    word = _CANDIDATES[best][0]
    segments = tuple(
        (_TURN[c], x) for c, x in zip(word, cands[best][1:], strict=True) if x > 0.0
    )
    return PlanarPath((float(q0[0]), float(q0[1]), float(q0[2])), float(r), segments, word)


def _merge(segments) -> tuple[tuple[int, float], ...]:
    """Drop empty segments and join neighbours of the same turn."""
    out: list[tuple[int, float]] = []
    for turn, length in segments:
        if length <= 0.0:
            continue
        if out and out[-1][0] == turn:
            out[-1] = (turn, out[-1][1] + length)
        else:
            out.append((turn, length))
    return tuple(out)


@dataclass(frozen=True)
class AirplanePath:
    """A 3D path: a planar path of arcs and straights flown at one constant slope.

    `segments` are (turn, horizontal length m, radius m); depth changes linearly with the
    horizontal distance, so the flight-path angle is constant and |d depth / ds| = |dz| / length.
    """

    start: tuple[float, float, float, float]  # north, east, depth, heading
    radius_m: float  # the smallest radius it turns at
    segments: tuple[tuple[int, float, float], ...]
    dz_m: float
    case: str  # "low", "medium" or "high"
    exact: bool = True  # False: a medium/high fit missed, so the path is flown shallower

    @property
    def horizontal_m(self) -> float:
        return float(sum(seg[1] for seg in self.segments))

    @property
    def length_m(self) -> float:
        return math.hypot(self.horizontal_m, self.dz_m)

    @property
    def slope(self) -> float:
        """d depth / ds along the path (s the 3D path length)."""
        length = self.length_m
        return self.dz_m / length if length > 0 else 0.0

    def _poses(self, sigma: np.ndarray) -> np.ndarray:
        """(n, e, heading) at horizontal distances sigma (sorted) along the path."""
        n0, e0, _, psi0 = self.start
        out = np.empty((sigma.size, 3))
        n, e, psi = n0, e0, psi0
        done = 0.0
        lo = 0
        for i, (turn, length, radius) in enumerate(self.segments):
            last = i == len(self.segments) - 1
            hi = sigma.size if last else int(np.searchsorted(sigma, done + length, side="right"))
            if hi > lo:
                pn, pe, pp = advance(n, e, psi, turn, sigma[lo:hi] - done, radius)
                out[lo:hi, 0], out[lo:hi, 1], out[lo:hi, 2] = pn, pe, pp
            n, e, psi = _advance1(n, e, psi, turn, length, radius)
            done += length
            lo = hi
        if not self.segments:
            out[:] = (n0, e0, psi0)
        return out

    def sample(self, step_m: float = 1.0) -> np.ndarray:
        """(M, 4) [north, east, depth, heading], evenly spaced no more than step_m apart (3D)."""
        return self.sample_count(max(1, math.ceil(self.length_m / step_m - 1e-9)))

    def sample_count(self, count: int) -> np.ndarray:
        """(count + 1, 4) [north, east, depth, heading] at even spacing along the path."""
        frac = np.linspace(0.0, 1.0, count + 1)
        out = np.empty((count + 1, 4))
        poses = self._poses(frac * self.horizontal_m)
        out[:, 0], out[:, 1], out[:, 3] = poses[:, 0], poses[:, 1], poses[:, 2]
        out[:, 2] = self.start[2] + frac * self.dz_m
        return out

    def state_at(self, s_m: float) -> np.ndarray:
        """[north, east, depth, heading] at 3D distance s_m along the path."""
        length = self.length_m
        frac = min(max(s_m / length, 0.0), 1.0) if length > 0 else 0.0
        pose = self._poses(np.array([frac * self.horizontal_m]))[0]
        return np.array([pose[0], pose[1], self.start[2] + frac * self.dz_m, pose[2]])


def airplane_length(q0, q1, r: float, gamma_max_rad: float) -> np.ndarray:
    """Length of the shortest Dubins-airplane path, broadcast over arrays of (n, e, depth, psi).

    Low altitude: sqrt(L^2 + dz^2) with L the planar length; otherwise the climb sets it:
    |dz| / sin(gamma_max). Both are lower bounds on any feasible path, so this is the optimum
    wherever the medium/high constructions fit exactly (all but some medium climbs between
    states closer than a few turn radii: there the planar lengths can have a gap).
    """
    n0, e0, z0, p0 = (np.asarray(x, float) for x in q0)
    n1, e1, z1, p1 = (np.asarray(x, float) for x in q1)
    planar = planar_length((n0, e0, p0), (n1, e1, p1), r)
    dz = np.abs(z1 - z0)
    low = dz <= planar * math.tan(gamma_max_rad)
    return np.where(low, np.hypot(planar, dz), dz / math.sin(gamma_max_rad))


def airplane_length_scalar(q0, q1, r: float, gamma_max_rad: float) -> float:
    """airplane_length for one pair of states, without numpy's per-call overhead."""
    planar = min(c[0] for c in planar_candidates_scalar((q0[0], q0[1], q0[3]),
                                                         (q1[0], q1[1], q1[3]), r))
    dz = abs(float(q1[2]) - float(q0[2]))
    if dz <= planar * math.tan(gamma_max_rad):
        return math.hypot(planar, dz)
    return dz / math.sin(gamma_max_rad)


def planar_length_scalar(q0, q1, r: float) -> float:
    return min(c[0] for c in planar_candidates_scalar(q0, q1, r))


def _advance1(n: float, e: float, psi: float, turn: int, length: float, r: float):
    """advance() for floats."""
    if turn == 0:
        return n + length * math.cos(psi), e + length * math.sin(psi), psi
    cn, ce = n - turn * r * math.sin(psi), e + turn * r * math.cos(psi)
    psi1 = psi + turn * length / r
    return cn + turn * r * math.sin(psi1), ce - turn * r * math.cos(psi1), psi1


def _refine(f, lo: float, hi: float, target: float) -> tuple[float, float]:
    """The smallest x in [lo, hi] with f(x) >= target, for a non-decreasing f.

    f(hi) >= target is assumed (to rounding); {x : f(x) >= target} is then an interval, so
    Brent's method on f - target converges to its left end even where f jumps (there like
    bisection).
    Returns (x, f(x)) with f(x) >= target; where f jumps over the target, f(x) - target says
    by how much.
    """
    f_lo = f(lo)
    if f_lo >= target:
        return lo, f_lo
    a, f_a, b, f_b = lo, f_lo, hi, f(hi)
    if f_b <= target:  # the target sits at hi itself (up to rounding)
        return b, f_b
    scale = max(1.0, abs(hi))
    # A coarse root, and a narrow bracket [a, b] around it with f(a) < target <= f(b).
    x = brentq(lambda v: f(v) - target, a, b, xtol=1e-7 * scale)
    for v in (x - 2e-7 * scale, x + 2e-7 * scale):
        if a < v < b:
            fv = f(v)
            if fv >= target:
                b, f_b = v, fv
            else:
                a, f_a = v, fv
    # Still rising steeply across that bracket: a jump, which refining would only pin down.
    if f_b - target <= _FIT_TOL_M * 1e-3 or (f_b - target > 1e-3 and f_b - f_a > 1e-3):
        return b, f_b
    x = brentq(lambda v: f(v) - target, a, b, xtol=1e-12 * scale,
               rtol=4 * np.finfo(float).eps)
    step = 1e-12 * scale
    while x < b:  # Brent may stop a hair below the crossing
        fx = f(x)
        if fx >= target:
            return x, fx
        x = min(x + step, b)
        step *= 4.0
    return b, f_b


Segments = tuple[tuple[int, float], ...]
# A lengthened planar path: (excess over the required length m, radius m, segments).
Fit = tuple[float, float, Segments]


def _bump_angle(extra_m: float, r: float) -> float:
    """theta in [0, pi] with 4 r (theta - sin theta) = extra_m (the S-bump's added length)."""
    lo, hi = 0.0, math.pi
    for _ in range(60):  # the left side is increasing in theta; 60 halvings reach 1e-18 rad
        mid = 0.5 * (lo + hi)
        if 4.0 * r * (mid - math.sin(mid)) < extra_m:
            lo = mid
        else:
            hi = mid
    return hi


def _fit_bump(base: PlanarPath, extra_m: float, at_start: bool) -> Fit | None:
    """Lengthen by an S-bump on the longest straight: arcs k theta, -k 2 theta, k theta.

    The bump ends on the straight's line with its heading, 4 r sin(theta) further on, and adds
    4 r (theta - sin theta), which grows continuously from 0 to 4 pi r; it fits when the
    straight is at least 4 r sin(theta) long. It sits at the straight's start (rising) or end
    (diving), and turns first the way of the arc it touches, so the two merge.
    """
    r = base.radius_m
    straights = [i for i, (turn, _) in enumerate(base.segments) if turn == 0]
    if not straights or extra_m > 4.0 * math.pi * r:
        return None
    i = max(straights, key=lambda j: base.segments[j][1])
    length = base.segments[i][1]
    theta = _bump_angle(extra_m, r)
    room = 4.0 * r * math.sin(theta)
    if room > length:
        return None
    segs = list(base.segments)
    near = i - 1 if at_start else i + 1
    k = segs[near][0] if 0 <= near < len(segs) else 1
    bump = [(k, r * theta), (-k, 2.0 * r * theta), (k, r * theta)]
    rest = [(0, length - room)]
    segs[i : i + 1] = bump + rest if at_start else rest + bump
    merged = _merge(segs)
    return sum(x for _, x in merged) - (base.length_m + extra_m), r, merged


def _fit_arc(q0, q1, r: float, need_m: float, at_start: bool, turn: int) -> Fit:
    """Lengthen by an intermediate arc, then the shortest Dubins path from where it ends.

    At the start: fly phi on the start circle, then Dubins (when that path leaves on the
    opposite turn this is Owen et al.'s intermediate circle). At the end: the mirror image.
    The length is non-decreasing in phi (triangle inequality), from L to L + 2 pi r over one
    turn, but it can jump where the best word changes.
    """
    if at_start:
        def pose(phi: float):
            return _advance1(q0[0], q0[1], q0[2], turn, r * phi, r)

        def total(phi: float) -> float:
            return r * phi + planar_length_scalar(pose(phi), q1, r)
    else:
        def pose(phi: float):
            # Back along the goal circle: flying r phi from here on `turn` ends at the goal.
            return _advance1(q1[0], q1[1], q1[2], turn, -r * phi, r)

        def total(phi: float) -> float:
            return r * phi + planar_length_scalar(q0, pose(phi), r)

    phi, _ = _refine(total, 0.0, TWO_PI, need_m)
    mid = pose(phi)
    if at_start:
        segs = _merge(((turn, r * phi), *planar_path(mid, q1, r).segments))
    else:
        segs = _merge((*planar_path(q0, mid, r).segments, (turn, r * phi)))
    return sum(x for _, x in segs) - need_m, r, segs


def _fit_radius(q0, q1, r: float, need_m: float, loops: int) -> Fit | None:
    """Owen et al.'s high-altitude fit: `loops` >= 1 full turns and a radius r' >= r with
    L(r') + 2 pi loops r' = need_m. L(r') is non-decreasing (a larger radius only removes
    paths), so the left side rises, from <= need_m at r' = r past it at need_m / (2 pi loops).
    """

    def total(radius: float) -> float:
        return planar_length_scalar(q0, q1, radius) + TWO_PI * loops * radius

    radius, length = _refine(total, r, need_m / (TWO_PI * loops), need_m)
    return length - need_m, radius, planar_path(q0, q1, radius).segments


def _lengthen(q0, q1, r: float, base: PlanarPath, need_m: float, at_start: bool) -> Fit:
    """A planar path of horizontal length need_m (>= L), or the least excess found."""
    extra = need_m - base.length_m
    tried: list[Fit] = []

    def done() -> bool:
        return bool(tried) and tried[-1][0] <= _FIT_TOL_M

    pref, other = _end_turn(base.segments, at_start), _end_turn(base.segments, not at_start)
    # Cheapest and most often exact first (measured on random queries).
    for fit in (
        lambda: _fit_bump(base, extra, at_start),
        lambda: _fit_arc(q0, q1, r, need_m, at_start, pref),
        lambda: _fit_arc(q0, q1, r, need_m, at_start, -pref),
        lambda: _fit_arc(q0, q1, r, need_m, not at_start, other),
        lambda: _fit_arc(q0, q1, r, need_m, not at_start, -other),
    ):
        result = fit()
        if result is not None:
            tried.append(result)
            if done():
                return result
    return min(tried, key=lambda f: f[0])


def _end_turn(segments: Segments, at_start: bool) -> int:
    """The turn of the first (or last) arc, or starboard when the path starts (ends) straight."""
    if not segments:
        return 1
    turn = segments[0][0] if at_start else segments[-1][0]
    return turn if turn != 0 else 1


def airplane_path(q0, q1, r: float, gamma_max_rad: float) -> AirplanePath:
    """The shortest Dubins-airplane path between (n, e, depth, heading) states.

    need = |dz| / tan(gamma_max) is the horizontal length the climb takes at gamma_max.
    Low altitude (need <= L, the planar length): the planar path at a constant slope.
    High altitude (need >= L + 2 pi r): k full helical turns and a radius r' >= r with
    L(r') + 2 pi k r' = need (Owen et al.). Medium altitude (in between): the planar path is
    lengthened to exactly need (an S-bump on its straight, or an intermediate arc at either
    end), so the whole path flies at gamma_max. Extra length goes at the start
    when rising (depth decreasing) and at the end when diving, so the vehicle stays shallow.
    If no fit is exact (the planar length can jump), the closest longer path is flown at a
    slope just under gamma_max and `exact` is False.
    """
    n0, e0, z0, p0 = (float(x) for x in q0)
    n1, e1, z1, p1 = (float(x) for x in q1)
    a, b = (n0, e0, p0), (n1, e1, p1)
    start = (n0, e0, z0, p0)
    dz = z1 - z0
    base = planar_path(a, b, r)
    need = abs(dz) / math.tan(gamma_max_rad)
    if need <= base.length_m * (1.0 + 1e-12):
        return AirplanePath(start, r, _with_radius(base.segments, r), dz, "low")
    at_start = dz < 0.0
    loops = math.floor((need - base.length_m) / (TWO_PI * r))
    if loops == 0:
        excess, radius, segs = _lengthen(a, b, r, base, need, at_start)
        return AirplanePath(start, radius, _with_radius(segs, radius), dz, "medium",
                            exact=excess <= _FIT_TOL_M)
    fit = _fit_radius(a, b, r, need, loops)
    if fit[0] <= _FIT_TOL_M:
        _, radius, segs = fit
        helix = (_end_turn(segs, at_start), TWO_PI * loops * radius, radius)
        path = _with_radius(segs, radius)
    else:
        # L(r') jumped over the target. Keep the planar path at r and widen only the helix:
        # loops of radius r_h on a circle through the start (or goal), with
        # 2 pi loops r_h = need - L; r_h >= r by the choice of loops, and always exact.
        radius = r
        r_helix = (need - base.length_m) / (TWO_PI * loops)
        helix = (_end_turn(base.segments, at_start), TWO_PI * loops * r_helix, r_helix)
        path = _with_radius(base.segments, r)
    segs3 = (helix, *path) if at_start else (*path, helix)
    return AirplanePath(start, radius, tuple(x for x in segs3 if x[1] > 0), dz, "high")


def _with_radius(segments: Segments, r: float) -> tuple[tuple[int, float, float], ...]:
    return tuple((turn, length, r) for turn, length in segments)
