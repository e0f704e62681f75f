"""Coverage in truth: the multibeam cast from the true poses onto the true world, gridded as
the detector and the mission's coverage grid (runtime/mission/coverage.py) grid soundings:
`gap_cell` squares from the area's lowest corner, a cell counted when its centre lies inside
the area, covered once it holds `min_soundings` soundings.

Casting all 256 beams of every ping costs a few ms a ping, too much for campaigns, so only a
subset is cast: beams picked from the sonar's own so that neighbouring soundings lie at most
`sample_spacing_m` apart on a flat seabed at the greatest altitude flown, and pings picked so
that the fan's outer edge moves at most that far between two cast ones. The default spacing is
a third of a cell (well under the half cell at which a cell could fall between two soundings);
each cast sounding stands for the beams and pings left out around it, so `min_soundings` above
one still counts about the soundings the sonar would have made. A ping over ground already
covered (fills, passes and circles fly over the survey) is not cast at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from schemas.frontseat import Mode
from schemas.geometry import as_polygon, contains
from schemas.scenario import Scenario
from schemas.timeline import TimelineEntry
from scoring.tracks import Track
from sim_frontseat.payload.multibeam import MultibeamSonar
from sim_frontseat.payload.payload import SONAR_MIN_DEPTH_M
from sim_frontseat.payload.world import World

SONAR_SILENT = (Mode.SURFACE, Mode.ENDED)  # the frontseat runs the sonar in every other mode
SPACING_OF_CELL = 1.0 / 3.0  # default sample spacing, as a fraction of gap_cell


@dataclass(frozen=True)
class TruthCoverage:
    counts: np.ndarray  # (rows, cols) soundings per cell, about the sonar's, up to min_soundings
    inside: np.ndarray  # (rows, cols) the cell's centre lies inside the area
    centers_n_m: np.ndarray
    centers_e_m: np.ndarray
    min_soundings: int
    pings: int  # pings the payload would have made
    pings_cast: int
    beams_cast: int
    sample_spacing_m: float

    @property
    def covered(self) -> np.ndarray:
        return (self.counts >= self.min_soundings - 1e-9) & self.inside

    @property
    def cells(self) -> int:
        return int(self.inside.sum())

    def percent(self) -> float:
        return 100.0 * int(self.covered.sum()) / self.cells if self.cells else 100.0


def ping_times(track: Track, scenario: Scenario, timeline: list[TimelineEntry]) -> np.ndarray:
    """The mission times the payload would ping at: each period's start within the track,
    sonar on (deep enough, outside sonar_off, in a mode that runs it)."""
    if len(track.t_s) < 2:
        return np.zeros(0)
    period = 1.0 / scenario.multibeam.rate
    first = math.ceil(track.t_s[0] / period - 1e-9)
    last = math.floor(track.t_s[-1] / period + 1e-9)
    t = np.arange(first, last + 1) * period
    on = np.interp(t, track.t_s, track.depth_m) >= SONAR_MIN_DEPTH_M
    for t0, t1 in scenario.survey.sonar_off:
        on &= ~((t >= t0) & (t < t1))
    if timeline:
        starts = np.asarray([e.t for e in timeline])
        modes = [e.mode for e in timeline]
        k = np.searchsorted(starts, t, side="right") - 1
        silent = np.asarray([m in SONAR_SILENT for m in modes])
        on &= ~((k >= 0) & silent[np.maximum(k, 0)])
    return t[on]


def truth_coverage(track: Track, scenario: Scenario, timeline: list[TimelineEntry],
                   world: World | None = None,
                   sample_spacing_m: float | None = None,
                   skip_covered: bool = True) -> TruthCoverage:
    """Coverage of the survey area by the sonar cast from the true track. `skip_covered`:
    a ping is not cast when every cell its fan can reach is covered already (it could not
    change what is covered). Its reach is bounded for certain: every beam is in the plane
    across the heading and no return lies deeper than the deepest seabed round the area, so no
    sounding lands farther across than that depth below the sonar times the tangent of the
    outermost beam. Then `counts` are right up to min_soundings, not beyond."""
    world = world or World(scenario)
    mb, ins = scenario.multibeam, scenario.inspection
    spacing = sample_spacing_m or ins.gap_cell * SPACING_OF_CELL
    poly = as_polygon(scenario.survey.area)
    cell = ins.gap_cell
    origin = poly.min(axis=0)
    shape = tuple(int(x) for x in np.ceil((poly.max(axis=0) - origin) / cell))
    i, j = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    centers_n, centers_e = origin[0] + (i + 0.5) * cell, origin[1] + (j + 0.5) * cell
    inside = contains(poly, centers_n, centers_e)
    counts = np.zeros(shape)

    t = ping_times(track, scenario, timeline)
    pings = len(t)
    n = np.interp(t, track.t_s, track.north_m)
    e = np.interp(t, track.t_s, track.east_m)
    d = np.interp(t, track.t_s, track.depth_m)
    h = np.interp(t, track.t_s, track.heading_rad)
    half = math.radians(mb.swath) / 2.0
    # A ping farther from the area than the fan reaches puts nothing in it.
    reach = mb.max_range * math.sin(half)
    near = shapely.distance(shapely.Polygon(poly), shapely.points(n, e)) <= reach
    sonar = MultibeamSonar(mb, world, scenario.seed)
    if not near.any():
        return TruthCoverage(counts, inside, centers_n, centers_e, ins.min_soundings, pings, 0,
                             0, spacing)
    n, e, d, h = n[near], e[near], d[near], h[near]
    altitude = np.clip(world.depth_below(n, e) - d, 0.0, mb.max_range)
    beams, beam_weight = _beams(sonar.beam_angles_rad, float(altitude.max()), spacing)
    edge = float(altitude.max()) * math.tan(half)
    cast, ping_weight = _pings(n, e, h, min(edge, reach), spacing)

    flat = counts.reshape(-1)
    need = ins.min_soundings - 1e-9
    deepest = _deepest_m(scenario, poly, reach)
    cast_count = 0
    for k, w in zip(cast, ping_weight, strict=True):
        across = min(reach, max(deepest - d[k], 0.0) * math.tan(half)) + cell / 4.0
        if skip_covered and _all_covered(flat, inside, origin, cell, n[k], e[k], float(h[k]),
                                         across, across, need):
            continue
        o = np.array([n[k], e[k], d[k]])
        dirs = sonar.directions(float(h[k]))[beams]
        r = world.cast(o, dirs, mb.max_range)
        cast_count += 1
        ok = np.isfinite(r)
        pts = o[:2] + r[ok, None] * dirs[ok, :2]
        ij = np.floor((pts - origin) / cell).astype(np.int64)
        good = (ij[:, 0] >= 0) & (ij[:, 1] >= 0) & (ij[:, 0] < shape[0]) & (ij[:, 1] < shape[1])
        np.add.at(flat, ij[good, 0] * shape[1] + ij[good, 1], beam_weight[ok][good] * w)
    return TruthCoverage(counts, inside, centers_n, centers_e, ins.min_soundings, pings,
                         cast_count, len(beams), spacing)


def _deepest_m(scenario: Scenario, poly: np.ndarray, reach_m: float) -> float:
    """A depth no seabed reaches within `reach_m` of the area: the smooth seabed's deepest on a
    2 m grid, plus its roughness many times over and the grid's own slack."""
    lo, hi = poly.min(axis=0) - reach_m, poly.max(axis=0) + reach_m
    gn, ge = np.meshgrid(np.arange(lo[0], hi[0] + 2.0, 2.0), np.arange(lo[1], hi[1] + 2.0, 2.0))
    sb = scenario.seabed
    slack = 2.0 * (abs(sb.slope[0]) + abs(sb.slope[1])) + 0.5
    return float(np.max(sb.depth_at(gn, ge))) + 6.0 * sb.roughness + slack


def _all_covered(flat: np.ndarray, inside: np.ndarray, origin: np.ndarray, cell_m: float,
                 north_m: float, east_m: float, heading_rad: float, port_m: float,
                 starboard_m: float, need: float) -> bool:
    """Whether every cell of the area under the fan's line (port_m to port, starboard_m to
    starboard of the ping, across its heading) holds `need` soundings already."""
    x = np.arange(-port_m, starboard_m + cell_m / 4.0, cell_m / 4.0)
    i = np.floor((north_m - math.sin(heading_rad) * x - origin[0]) / cell_m).astype(np.int64)
    j = np.floor((east_m + math.cos(heading_rad) * x - origin[1]) / cell_m).astype(np.int64)
    rows, cols = inside.shape
    ok = (i >= 0) & (j >= 0) & (i < rows) & (j < cols)
    k = i[ok] * cols + j[ok]
    k = k[inside.reshape(-1)[k]]
    return bool((flat[k] >= need).all())


def _beams(angles_rad: np.ndarray, altitude_m: float,
           spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the beams to cast, neighbours at most spacing_m apart on a flat seabed
    altitude_m below, and how many of the sonar's beams each stands for."""
    return _thinned(max(altitude_m, 1e-3) * np.tan(angles_rad), spacing_m)


def _pings(n: np.ndarray, e: np.ndarray, h: np.ndarray, edge_m: float,
           spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the pings to cast, the fan's outer edge moving at most spacing_m between
    two (along track, plus the turn's sweep there), and how many pings each stands for."""
    step = np.hypot(np.diff(n), np.diff(e)) + np.abs(np.diff(h)) * edge_m
    return _thinned(np.concatenate([[0.0], np.cumsum(step)]), spacing_m)


def _thinned(run: np.ndarray, spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices into a rising coordinate `run`, neighbours at most spacing_m apart along it
    (and never the same), first and last kept; and how many of all each stands for: each
    goes to the kept one nearest in index."""
    picked = [0]
    while picked[-1] < len(run) - 1:
        cur = picked[-1]
        nxt = int(np.searchsorted(run, run[cur] + spacing_m, side="right")) - 1
        picked.append(min(max(nxt, cur + 1), len(run) - 1))
    idx = np.asarray(picked)
    mid = np.concatenate([[0.0], (idx[:-1] + idx[1:]) / 2.0, [len(run)]])
    return idx, np.diff(np.ceil(mid - 1e-9))
