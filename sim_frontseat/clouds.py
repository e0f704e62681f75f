"""Synthetic multibeam surveys with their ground truth, for the detector's tests and benchmark.

A vehicle flies straight north-south lanes at a fixed depth; each ping casts a fan of beams
across track, ray-cast onto a seabed of a plane and Gaussian hills with boxes and cylinders
standing on it (their tops follow the local slope; their walls are hit by the outer beams of
the lanes beside them, and they cast acoustic shadows); the range gets Gaussian noise, so
soundings scatter along their beam as an echo sounder's do. Holes remove every sounding
inside them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from schemas.scenario import BoxTarget, CylinderTarget, Hill, Seabed

__all__ = [
    "BoxTarget",
    "Cloud",
    "CylinderTarget",
    "Disc",
    "Hill",
    "LShape",
    "Lawnmower",
    "RectHole",
    "Seabed",
    "TruthTarget",
    "survey",
]


@dataclass(frozen=True)
class RectHole:
    """A hole [n0, n1] x [e0, e1], m."""

    n0: float
    e0: float
    n1: float
    e1: float

    def contains(self, n: np.ndarray, e: np.ndarray) -> np.ndarray:
        return (n >= self.n0) & (n <= self.n1) & (e >= self.e0) & (e <= self.e1)


@dataclass(frozen=True)
class LShape:
    """An L: two rectangles sharing a corner block."""

    a: RectHole
    b: RectHole

    def contains(self, n: np.ndarray, e: np.ndarray) -> np.ndarray:
        return self.a.contains(n, e) | self.b.contains(n, e)


@dataclass(frozen=True)
class Disc:
    n: float
    e: float
    radius: float

    def contains(self, n: np.ndarray, e: np.ndarray) -> np.ndarray:
        return (n - self.n) ** 2 + (e - self.e) ** 2 <= self.radius**2


@dataclass(frozen=True)
class Lawnmower:
    """A lawnmower over the rectangle [n0, n1] x [e0, e1], lanes along north."""

    n0: float = 0.0
    n1: float = 100.0
    e0: float = 0.0
    e1: float = 120.0
    lanes_e: tuple[float, ...] = (0.0, 35.0, 70.0, 105.0, 140.0)
    skip_lanes: tuple[int, ...] = ()
    depth_m: float = 10.0
    speed_mps: float = 1.5
    rate_hz: float = 2.0
    beams: int = 128
    swath_deg: float = 120.0
    max_range_m: float = 150.0
    noise_m: float = 0.05
    run_in_m: float = 10.0  # lanes start and end this far beyond the area

    @property
    def area(self) -> list[tuple[float, float]]:
        return [(self.n0, self.e0), (self.n0, self.e1), (self.n1, self.e1), (self.n1, self.e0)]


@dataclass(frozen=True)
class TruthTarget:
    """A target as the detector should report it."""

    center: tuple[float, float]
    length: float
    width: float
    height: float  # of its top above the seabed at its centre (the top follows the slope)
    yaw_deg: float  # of the long axis, clockwise from north, [0, 180)
    top_depth: float  # of the shallowest point of its top
    radius_m: float  # of the horizontal circle that holds its footprint
    kind: str


@dataclass
class Cloud:
    soundings: np.ndarray  # (N, 3) float32 [north, east, depth]
    area: list[tuple[float, float]]
    seabed: Seabed
    targets: list[TruthTarget]
    holes: list
    _lanes: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(repr=False)

    def covered(self, n: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Inside some flown swath (by the bare seabed's footprint) and in no hole."""
        n = np.asarray(n, float)
        e = np.asarray(e, float)
        out = np.zeros(np.broadcast(n, e).shape, dtype=bool)
        for pn, lo, hi in self._lanes:
            along = (n >= pn[0]) & (n <= pn[-1])
            out |= along & (e >= np.interp(n, pn, lo)) & (e <= np.interp(n, pn, hi))
        for h in self.holes:
            out &= ~h.contains(n, e)
        return out

    def near_target(self, n: np.ndarray, e: np.ndarray, margin_m: float) -> np.ndarray:
        n = np.asarray(n, float)
        e = np.asarray(e, float)
        out = np.zeros(np.broadcast(n, e).shape, dtype=bool)
        for t in self.targets:
            r = t.radius_m + margin_m
            out |= (n - t.center[0]) ** 2 + (e - t.center[1]) ** 2 <= r * r
        return out


def _track_near(start: np.ndarray, end: np.ndarray, centre: tuple[float, float],
                radius: float) -> np.ndarray:
    """Per ray: may its plan-view track start -> end reach the circle? (Bounding boxes
    overlap: a few comparisons, and never a ray that does reach it left out.)"""
    lo, hi = np.minimum(start, end), np.maximum(start, end)
    c = np.asarray(centre)
    return ((lo <= c + radius) & (hi >= c - radius)).all(axis=1)


def _seabed_hit(seabed: Seabed, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Range along each ray (o + t d, depth positive down) to the seabed, by fixed point.

    Converges while |slope| * tan(beam angle) < 1, true for any seabed a survey flies over.
    """
    t = (seabed.depth_at(o[:, 0], o[:, 1]) - o[:, 2]) / d[:, 2]
    for _ in range(40):
        p = o + t[:, None] * d
        t_new = (seabed.depth_at(p[:, 0], p[:, 1]) - o[:, 2]) / d[:, 2]
        if np.max(np.abs(t_new - t)) < 1e-6:
            return t_new
        t = t_new
    return t


@dataclass(frozen=True)
class _Placed:
    """A target set on the seabed: its top and base follow the seabed's tangent plane at its
    centre (a shear that keeps the walls vertical; for seabed slopes of a few degrees the same
    as tilting it). Depths in the frame z' = depth - ground - grad . (p - centre)."""

    target: BoxTarget | CylinderTarget
    ground: float
    grad: np.ndarray
    top: float  # z' of the top, -height
    bottom: float  # z' of the buried base

    def frame(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rays in the target's frame: horizontal origin relative to its centre, z', dz'."""
        rel = o[:, :2] - np.asarray(self.target.center)
        oz = o[:, 2] - self.ground - rel @ self.grad
        dz = d[:, 2] - d[:, :2] @ self.grad
        return rel, oz, dz

    def hit(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        rel, oz, dz = self.frame(o, d)
        if self.target.kind == "box":
            return _box_hit(rel, oz, d[:, :2], dz, self.target, self.top, self.bottom)
        return _cylinder_hit(rel, oz, d[:, :2], dz, self.target.radius, self.top, self.bottom)


def _box_hit(rel, oz, dh, dz, box: BoxTarget, top: float, bottom: float) -> np.ndarray:
    """Entry range of each ray into an oriented box (slab method), inf where it misses."""
    yaw = np.radians(box.yaw)
    u = np.array([np.cos(yaw), np.sin(yaw)])
    v = np.array([-np.sin(yaw), np.cos(yaw)])
    lo = [-box.size[0] / 2, -box.size[1] / 2, top]
    hi = [box.size[0] / 2, box.size[1] / 2, bottom]
    origin = [rel @ u, rel @ v, oz]
    direction = [dh @ u, dh @ v, dz]
    t_near = np.full(len(rel), -np.inf)
    t_far = np.full(len(rel), np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(3):
            t1 = (lo[k] - origin[k]) / direction[k]
            t2 = (hi[k] - origin[k]) / direction[k]
            t_near = np.maximum(t_near, np.nan_to_num(np.minimum(t1, t2), nan=-np.inf))
            t_far = np.minimum(t_far, np.nan_to_num(np.maximum(t1, t2), nan=np.inf))
    hit = (t_near <= t_far) & (t_near > 0)
    return np.where(hit, t_near, np.inf)


def _cylinder_hit(rel, oz, dh, dz, radius: float, top: float, bottom: float) -> np.ndarray:
    """Entry range of each ray into an upright cylinder (top disc or wall), inf where it misses."""
    t_top = (top - oz) / dz
    at_top = rel + t_top[:, None] * dh
    best = np.where((at_top**2).sum(1) <= radius**2, t_top, np.inf)
    a = (dh**2).sum(1)
    b = 2 * (rel * dh).sum(1)
    c = (rel**2).sum(1) - radius**2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t_wall = (-b - np.sqrt(disc)) / (2 * a)
    z = oz + t_wall * dz
    wall = (disc >= 0) & (a > 0) & (t_wall > 0) & (z >= top) & (z <= bottom)
    return np.minimum(best, np.where(wall, t_wall, np.inf))


def _place(seabed: Seabed, tgt: BoxTarget | CylinderTarget) -> tuple[TruthTarget, _Placed]:
    """The target's truth, and the target set on the seabed."""
    cn, ce = tgt.center
    ground = float(seabed.depth_at(cn, ce))
    h = 0.01
    grad = np.array([
        float(seabed.depth_at(cn + h, ce) - seabed.depth_at(cn - h, ce)) / (2 * h),
        float(seabed.depth_at(cn, ce + h) - seabed.depth_at(cn, ce - h)) / (2 * h),
    ])
    if tgt.kind == "box":
        length, width, height = tgt.size
        yaw = tgt.yaw % 180.0
        if width > length:
            length, width, yaw = width, length, (yaw + 90.0) % 180.0
        radius = 0.5 * float(np.hypot(length, width))
        y = np.radians(tgt.yaw)
        u = np.array([np.cos(y), np.sin(y)]) * tgt.size[0] / 2
        v = np.array([-np.sin(y), np.cos(y)]) * tgt.size[1] / 2
        rise = min(float(grad @ (su * u + sv * v)) for su in (-1, 1) for sv in (-1, 1))
    else:
        length = width = 2 * tgt.radius
        height, yaw, radius = tgt.height, 0.0, tgt.radius
        rise = -float(np.linalg.norm(grad)) * radius
    ang = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    rn, re = cn + radius * np.cos(ang), ce + radius * np.sin(ang)
    tangent = ground + grad[0] * (rn - cn) + grad[1] * (re - ce)
    bury = float(np.max(seabed.depth_at(rn, re) - tangent, initial=0.0)) + 1.0
    truth = TruthTarget((cn, ce), length, width, height, yaw, ground - height + rise, radius,
                        tgt.kind)
    return truth, _Placed(tgt, ground, grad, -height, bury)


def _lane_rays(plan: Lawnmower, k: int, lane_e: float, north: np.ndarray,
               theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lane k's pings, beam by beam: the norths flown (in flight order), each ray's origin and
    its direction (a fan across track, down)."""
    heading = 0.0 if k % 2 == 0 else np.pi
    pn = north if k % 2 == 0 else north[::-1]
    starboard = np.array([-np.sin(heading), np.cos(heading)])
    o = np.column_stack(
        [np.repeat(pn, plan.beams), np.full(len(pn) * plan.beams, lane_e),
         np.full(len(pn) * plan.beams, plan.depth_m)]
    )
    s = np.tile(np.sin(theta), len(pn))
    d = np.column_stack([s * starboard[0], s * starboard[1], np.tile(np.cos(theta), len(pn))])
    return pn, o, d


def _footprint(plan: Lawnmower, pn: np.ndarray, o: np.ndarray, d: np.ndarray,
               t_bed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The swath's footprint on the bare seabed, for the coverage truth: (north, lowest east,
    highest east) of each ping, by north."""
    in_range = (t_bed <= plan.max_range_m).reshape(len(pn), plan.beams)
    e_bed = (o[:, 1] + t_bed * d[:, 1]).reshape(len(pn), plan.beams)
    lo = np.where(in_range, e_bed, np.inf).min(1)
    hi = np.where(in_range, e_bed, -np.inf).max(1)
    srt = np.argsort(pn)
    return pn[srt], lo[srt], hi[srt]


def _soundings(plan: Lawnmower, placed: list[tuple[TruthTarget, _Placed]], o: np.ndarray,
               d: np.ndarray, t_bed: np.ndarray, spikes: float,
               rng: np.random.Generator) -> np.ndarray:
    """Each ray's first echo, the seabed's or a target's, in range and blurred by noise; a
    `spikes` share of them false echoes part of the way down."""
    t = t_bed
    for truth, target in placed:
        # Only rays whose plan-view track, from the sonar to the bare seabed, crosses the
        # target's footprint circle can meet it before the seabed.
        near = _track_near(o[:, :2], o[:, :2] + t_bed[:, None] * d[:, :2],
                           truth.center, truth.radius_m)
        if near.any():
            t[near] = np.minimum(t[near], target.hit(o[near], d[near]))
    keep = t <= plan.max_range_m
    o, d, t = o[keep], d[keep], t[keep]
    t = t + rng.normal(0.0, plan.noise_m, len(t))
    if spikes > 0:
        bad = rng.random(len(t)) < spikes
        t[bad] *= rng.uniform(0.05, 0.7, int(bad.sum()))
    return o + t[:, None] * d


def _strays(plan: Lawnmower, seabed: Seabed, placed: list[tuple[TruthTarget, _Placed]],
            strays: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Small groups (2 or 3) of false echoes 0.6 to 3 m above the seabed, 3 m clear of the
    targets."""
    n = rng.uniform(plan.n0, plan.n1, 4 * strays)
    e = rng.uniform(plan.e0, plan.e1, 4 * strays)
    clear = np.ones(len(n), dtype=bool)
    for t, _ in placed:
        clear &= np.hypot(n - t.center[0], e - t.center[1]) > t.radius_m + 3.0
    n, e = n[clear][:strays], e[clear][:strays]
    groups = []
    for gn, ge in zip(n, e, strict=True):
        size = int(rng.integers(2, 4))
        pn_ = gn + rng.normal(0, 0.3, size)
        pe_ = ge + rng.normal(0, 0.3, size)
        pz = seabed.depth_at(pn_, pe_) - rng.uniform(0.6, 3.0, size)
        groups.append(np.column_stack([pn_, pe_, pz]))
    return groups


def survey(
    plan: Lawnmower,
    seabed: Seabed,
    targets: Sequence[BoxTarget | CylinderTarget] = (),
    holes: Sequence = (),
    spikes: float = 0.0,
    strays: int = 0,
    seed: int = 0,
) -> Cloud:
    """Fly the survey and return its soundings with the ground truth.

    spikes: fraction of soundings replaced by a false echo from 5 to 70 % of the way down the
    beam; strays: that many small groups (2 or 3) of false echoes 0.6 to 3 m above the seabed,
    kept 3 m clear of the targets (over a target they would be part of it, for all one knows).
    """
    rng = np.random.default_rng(seed)
    half = np.radians(plan.swath_deg / 2)
    theta = np.linspace(-half, half, plan.beams)
    step = plan.speed_mps / plan.rate_hz
    north = np.arange(plan.n0 - plan.run_in_m, plan.n1 + plan.run_in_m + step / 2, step)
    placed = [_place(seabed, t) for t in targets]

    out = []
    lanes = []
    for k, lane_e in enumerate(plan.lanes_e):
        if k in plan.skip_lanes:
            continue
        pn, o, d = _lane_rays(plan, k, lane_e, north, theta)
        t_bed = _seabed_hit(seabed, o, d)
        lanes.append(_footprint(plan, pn, o, d, t_bed))
        out.append(_soundings(plan, placed, o, d, t_bed, spikes, rng))
    pts = np.concatenate(out) if out else np.zeros((0, 3))
    if strays > 0:
        pts = np.vstack([pts, *_strays(plan, seabed, placed, strays, rng)])
    for h in holes:
        pts = pts[~h.contains(pts[:, 0], pts[:, 1])]
    return Cloud(
        soundings=pts.astype(np.float32),
        area=plan.area,
        seabed=seabed,
        targets=[t for t, _ in placed],
        holes=list(holes),
        _lanes=lanes,
    )
