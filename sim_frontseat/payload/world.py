"""The simulated world: the scenario's seabed and the targets standing on it.

The seabed is the scenario's smooth surface (plane and Gaussian hills) plus seeded
small-scale roughness; boxes (with yaw) and upright cylinders stand on it. The world answers
two questions: what is below a point (for the altimeter) and where rays first hit something
(for the multibeam).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas.scenario import BoxTarget, CylinderTarget, Scenario

ROUGHNESS_CELL_M = 2.0  # correlation length of the small-scale noise
ROUGHNESS_MARGIN_M = 400.0  # beyond the survey area, the noise field goes on this far
EMBED_M = 0.5  # targets sink this far into the seabed, so no ray slips under them
MARCH_STEP_M = 1.5  # first pass along a ray; a root is then refined in SECTIONS rounds
MARCH_CHUNK = 12  # steps marched at once before looking which rays are done
SECTION_POINTS = 15  # each round cuts the bracket into 16: two rounds take 1.5 m to 6 mm,
SECTIONS = 2  # and the straight line between the ends then comes within a fraction of a mm


@dataclass(frozen=True)
class OrientedBox:
    """An oriented box: centre, half extents along and across its yaw, depth span."""

    north_m: float
    east_m: float
    half_length_m: float
    half_width_m: float
    yaw_rad: float
    top_depth_m: float
    bottom_depth_m: float


@dataclass(frozen=True)
class Cylinder:
    north_m: float
    east_m: float
    radius_m: float
    top_depth_m: float
    bottom_depth_m: float


class World:
    """The seabed and targets of one scenario; deterministic for a given seed."""

    def __init__(self, scenario: Scenario) -> None:
        self.seabed = scenario.seabed
        rng = np.random.default_rng([scenario.seed, 1])
        area = np.asarray(scenario.survey.area, dtype=float)
        points = np.vstack([area, np.asarray(scenario.start, float)[None, :]])
        self._noise_origin = points.min(axis=0) - ROUGHNESS_MARGIN_M
        extent = points.max(axis=0) + ROUGHNESS_MARGIN_M - self._noise_origin
        shape = np.ceil(extent / ROUGHNESS_CELL_M).astype(int) + 2
        # Bilinear interpolation of independent grid values keeps (2/3)^2 of their variance
        # on average; scale them up so that the seabed's roughness is the scenario's std.
        self._noise = rng.standard_normal(shape) * (self.seabed.roughness * 1.5)
        self._noise_flat = self._noise.ravel()
        # The noise never exceeds this, so rays can march over the smooth seabed alone.
        self._noise_bound = float(np.abs(self._noise).max()) if self._noise.size else 0.0
        # The shallowest the seabed gets around here: no ray can hit it before that depth.
        gn, ge = np.meshgrid(
            np.linspace(self._noise_origin[0], self._noise_origin[0] + extent[0], 200),
            np.linspace(self._noise_origin[1], self._noise_origin[1] + extent[1], 200))
        self._shallowest_m = float(self.seabed.depth_at(gn, ge).min()) - self._noise_bound - 1.0
        self.boxes: list[OrientedBox] = []
        self.cylinders: list[Cylinder] = []
        for t in scenario.targets:
            base = float(self.seabed_depth(t.center[0], t.center[1]))
            if isinstance(t, BoxTarget):
                length, width, height = t.size
                self.boxes.append(OrientedBox(t.center[0], t.center[1], length / 2, width / 2,
                                      math.radians(t.yaw), base - height, base + EMBED_M))
            elif isinstance(t, CylinderTarget):
                self.cylinders.append(Cylinder(t.center[0], t.center[1], t.radius,
                                               base - t.height, base + EMBED_M))

    # -- the seabed ----------------------------------------------------------------------

    def roughness(self, north: np.ndarray, east: np.ndarray) -> np.ndarray:
        """Bilinear interpolation of the seeded noise grid; zero outside it."""
        if self.seabed.roughness == 0.0:
            return np.zeros(np.broadcast(north, east).shape)
        gi = (np.asarray(north, float) - self._noise_origin[0]) * (1.0 / ROUGHNESS_CELL_M)
        gj = (np.asarray(east, float) - self._noise_origin[1]) * (1.0 / ROUGHNESS_CELL_M)
        rows, cols = self._noise.shape
        inside = (gi >= 0) & (gj >= 0) & (gi < rows - 1) & (gj < cols - 1)
        gi = np.where(inside, gi, 0.0)
        gj = np.where(inside, gj, 0.0)
        i = gi.astype(np.intp)
        j = gj.astype(np.intp)
        fi, fj = gi - i, gj - j
        flat = self._noise_flat
        k = i * cols + j
        v = ((1 - fi) * ((1 - fj) * flat.take(k) + fj * flat.take(k + 1))
             + fi * ((1 - fj) * flat.take(k + cols) + fj * flat.take(k + cols + 1)))
        return v * inside

    def seabed_depth(self, north, east) -> np.ndarray:
        """Seabed depth (m, positive down) with roughness, targets excluded."""
        return self.seabed.depth_at(north, east) + self.roughness(north, east)

    def depth_below(self, north, east) -> np.ndarray:
        """Depth of whatever is directly below: the seabed or a target's top."""
        n = np.asarray(north, float)
        e = np.asarray(east, float)
        d = self.seabed_depth(n, e)
        for b in self.boxes:
            c, s = math.cos(b.yaw_rad), math.sin(b.yaw_rad)
            along = (n - b.north_m) * c + (e - b.east_m) * s
            across = -(n - b.north_m) * s + (e - b.east_m) * c
            over = (np.abs(along) <= b.half_length_m) & (np.abs(across) <= b.half_width_m)
            d = np.where(over, np.minimum(d, b.top_depth_m), d)
        for cy in self.cylinders:
            over = (n - cy.north_m) ** 2 + (e - cy.east_m) ** 2 <= cy.radius_m**2
            d = np.where(over, np.minimum(d, cy.top_depth_m), d)
        return d

    # -- rays ----------------------------------------------------------------------------

    def cast(self, origin: np.ndarray, directions: np.ndarray, max_range_m: float) -> np.ndarray:
        """Distance along each unit direction (K, 3) [n, e, down] from origin (3,) to the
        first thing hit, or inf beyond max_range_m."""
        t = self._cast_seabed(origin, directions, max_range_m)
        for b in self.boxes:
            t = np.minimum(t, _ray_box(origin, directions, b))
        for cy in self.cylinders:
            t = np.minimum(t, _ray_cylinder(origin, directions, cy))
        return np.where(t <= max_range_m, t, np.inf)

    def _cast_seabed(self, origin: np.ndarray, d: np.ndarray, max_range_m: float) -> np.ndarray:
        # March all rays at once over the smooth seabed raised by the noise bound (the rough
        # seabed never reaches above it), then refine on the rough seabed. Nothing is hit above
        # the shallowest seabed, so each ray starts there; the march goes on in chunks only for
        # the rays that have not hit yet.
        dz = np.maximum(d[:, 2], 1e-3)
        start = np.clip((self._shallowest_m - origin[2]) / dz, 0.0, max_range_m)
        lo = np.full(len(d), np.inf)
        hit = np.zeros(len(d), dtype=bool)
        todo = np.arange(len(d))
        chunk = np.arange(MARCH_CHUNK) * MARCH_STEP_M
        while todo.size:
            ts = start[todo, None] + chunk[None, :]
            p = origin[None, None, :] + ts[..., None] * d[todo, None, :]
            lifted = self.seabed.depth_at(p[..., 0], p[..., 1]) - self._noise_bound
            # One step past max_range still brackets a hit just inside it.
            below = (lifted - p[..., 2] <= 0.0) & (ts <= max_range_m + MARCH_STEP_M)
            got = below.any(axis=1)
            first = np.argmax(below, axis=1)
            done = todo[got]
            lo[done] = np.maximum(ts[got, first[got]] - MARCH_STEP_M, 0.0)
            hit[done] = True
            start[todo] += MARCH_CHUNK * MARCH_STEP_M
            todo = todo[~got & (start[todo] <= max_range_m)]
        idx = np.flatnonzero(hit)
        t = np.full(len(d), np.inf)
        if idx.size == 0:
            return t
        dd = d[idx]
        a = lo[idx]
        # The rough surface lies at most two noise bounds below the lifted one: from the
        # lifted crossing on, look at MARCH_STEP_M of ray at a time, in SECTION_POINTS pieces
        # (a grazing ray may dip into a bump and out again within one step), until each ray's
        # first piece end in the seabed brackets its first touch.
        pieces = np.arange(SECTION_POINTS + 2) / (SECTION_POINTS + 1)  # both ends included
        fa, b, fb = np.empty(len(idx)), np.empty(len(idx)), np.empty(len(idx))
        open_ = np.arange(len(idx))
        for _ in range(200):
            s = a[open_, None] + MARCH_STEP_M * pieces
            # Its start is in water: above the lifted seabed, or looked at in the last round.
            got, *bracket = _first_dry(s, self._water_above(origin, dd[open_], s))
            done = open_[got]
            a[done], fa[done], b[done], fb[done] = (x[got] for x in bracket)
            open_ = open_[~got]
            if open_.size == 0:
                break
            a[open_] += MARCH_STEP_M
        t[idx] = self._first_crossing(origin, dd, a, b, fa, fb)
        t[idx[open_]] = np.inf  # never under the seabed after all (cannot happen: its bound)
        return t

    def _water_above(self, origin: np.ndarray, d: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Height (m) of the rough seabed below the points at distances `s` (rays, points)
        along rays `d`; negative under it."""
        q = origin + s[..., None] * d[:, None, :]
        return self.seabed_depth(q[..., 0], q[..., 1]) - q[..., 2]

    def _first_crossing(self, origin: np.ndarray, d: np.ndarray, a: np.ndarray,
                        b: np.ndarray, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
        """Distance along each ray where it enters the rough seabed, between `a` (in water,
        `fa` above the seabed) and `b` (in it, `fb`): the bracket is cut into many pieces at
        once (numpy's cost is per call, not per point), then the last piece is taken as
        straight."""
        inner = np.arange(1, SECTION_POINTS + 1) / (SECTION_POINTS + 1)
        for _ in range(SECTIONS - 1):  # the march above was the first round
            s = np.column_stack([a, a[:, None] + (b - a)[:, None] * inner, b])
            f = np.column_stack([fa, self._water_above(origin, d, s[:, 1:-1]), fb])
            _, a, fa, b, fb = _first_dry(s, f)  # its end is in the seabed: always one
        return a + (b - a) * np.clip(fa / np.maximum(fa - fb, 1e-12), 0.0, 1.0)


def _first_dry(s: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, ...]:
    """For rows of points `s` along rays with their heights above the seabed `f`, the first
    piece that ends in the seabed, after the first point: (rows that have one, its start and
    the height there, its end and the height there)."""
    dry = f[:, 1:] <= 0.0
    k = np.argmax(dry, axis=1) + 1
    rows = np.arange(len(s))
    return dry.any(axis=1), s[rows, k - 1], f[rows, k - 1], s[rows, k], f[rows, k]


def _ray_box(o: np.ndarray, d: np.ndarray, b: OrientedBox) -> np.ndarray:
    """Slab test in the box's own frame; inf where the ray misses."""
    c, s = math.cos(b.yaw_rad), math.sin(b.yaw_rad)
    rel = o - np.array([b.north_m, b.east_m, 0.0])
    o_local = np.array([rel[0] * c + rel[1] * s, -rel[0] * s + rel[1] * c, o[2]])
    d_local = np.column_stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c, d[:, 2]])
    lo = np.array([-b.half_length_m, -b.half_width_m, b.top_depth_m])
    hi = np.array([b.half_length_m, b.half_width_m, b.bottom_depth_m])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # near-parallel rays
        t1 = (lo - o_local) / d_local
        t2 = (hi - o_local) / d_local
    # A ray parallel to a slab is inside it for all t (no bound from that axis), or never
    # (both bounds at infinity, so the near one exceeds any far one).
    parallel = d_local == 0
    inside = (o_local >= lo) & (o_local <= hi)
    t1 = np.where(parallel, np.where(inside, -np.inf, np.inf), t1)
    t2 = np.where(parallel, np.inf, t2)
    t_near = np.minimum(t1, t2).max(axis=1)
    t_far = np.maximum(t1, t2).min(axis=1)
    ok = (t_near <= t_far) & (t_far >= 0)
    return np.where(ok, np.maximum(t_near, 0.0), np.inf)


def _ray_cylinder(o: np.ndarray, d: np.ndarray, cy: Cylinder) -> np.ndarray:
    """First hit on an upright cylinder's side or top; inf where the ray misses."""
    px, py = o[0] - cy.north_m, o[1] - cy.east_m
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    bq = 2 * (px * d[:, 0] + py * d[:, 1])
    cq = px**2 + py**2 - cy.radius_m**2
    disc = bq**2 - 4 * a * cq
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = (-bq - np.sqrt(np.maximum(disc, 0))) / (2 * a)
    z_side = o[2] + t_side * d[:, 2]
    side_ok = (disc >= 0) & (a > 0) & (t_side >= 0) & (z_side >= cy.top_depth_m) & (
        z_side <= cy.bottom_depth_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_top = (cy.top_depth_m - o[2]) / d[:, 2]
    qx, qy = px + t_top * d[:, 0], py + t_top * d[:, 1]
    top_ok = (d[:, 2] > 0) & (t_top >= 0) & (qx**2 + qy**2 <= cy.radius_m**2)
    t = np.full(len(d), np.inf)
    t = np.where(side_ok, t_side, t)
    return np.where(top_ok, np.minimum(t, t_top), t)
