"""The multibeam's two artefacts of the real ocean (design 4.2), made test-side from the
simulator's own world: spikes (a return from anywhere along the beam) and a sound-speed error
(the beams really go elsewhere and ranges stretch, so the outer soundings curl: the smile).

Every ping is ray-cast through `World` as the simulator's sonar does it, beam by beam from the
vehicle's pose, and it also says which of its soundings are spikes: the truth a test holds the
detector to. With no artefacts it gives exactly the simulator's clean ping.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from schemas.geometry import contains
from schemas.scenario import BoxTarget, Scenario
from services.detector.detection import Detection, Findings
from sim_frontseat.payload.multibeam import MultibeamSonar
from sim_frontseat.payload.world import World
from sim_frontseat.protocol.survey import lane_pieces
from sim_frontseat.random_worlds import EDGE_M

# Target centres in a cropped world are this far apart at least (their boxes never touch:
# the random worlds' largest is 20 x 8 m).
TARGET_SPACING_M = 25.0

NOMINAL_SOUND_SPEED_MPS = 1500.0
CENTRE_TOL_M = 2.0  # a found target sits on a true one this far beyond its half-size


@dataclass(frozen=True)
class Artefacts:
    outliers: float = 0.0  # fraction of soundings that are spikes
    sound_speed_error_mps: float = 0.0  # the sonar believes c' = c + this


@dataclass(frozen=True)
class Survey:
    """Soundings (N, 3) [north, east, depth] float32, and which of them are spikes."""

    soundings: np.ndarray
    spike: np.ndarray  # (N,) bool

    @property
    def seabed(self) -> np.ndarray:
        """The soundings that are real returns (smiled or not), without the spikes."""
        return self.soundings[~self.spike]


def true_angles_rad(nominal_rad: np.ndarray, sound_speed_error_mps: float) -> np.ndarray:
    """Where beams steered at the nominal angles really go (Snell at the array): the sonar
    steers for c' = c + error, so sin(true) = (c / c') sin(nominal)."""
    c = NOMINAL_SOUND_SPEED_MPS
    s = np.clip(c / (c + sound_speed_error_mps) * np.sin(nominal_rad), -1.0, 1.0)
    return np.arcsin(s)


def fan(angles_rad: np.ndarray, heading_rad: float) -> np.ndarray:
    """(beams, 3) unit vectors [n, e, down] at these across-track angles (+ to starboard)."""
    starboard = np.array([-math.sin(heading_rad), math.cos(heading_rad), 0.0])
    a = np.asarray(angles_rad)[:, None]
    return np.sin(a) * starboard[None, :] + np.cos(a) * np.array([0.0, 0.0, 1.0])[None, :]


class ArtefactSonar:
    """The simulator's multibeam with spikes and a sound-speed error laid on its pings.

    Range noise comes from the same generator as the simulator's (so, with no artefacts, the
    same pings); the spikes and their ranges from a stream of their own, so that the real
    returns of one survey are the same whatever its outlier rate.
    """

    def __init__(self, scenario: Scenario, artefacts: Artefacts, world: World | None = None):
        self.spec = scenario.multibeam
        self.world = world or World(scenario)
        self.clean = MultibeamSonar(self.spec, self.world, scenario.seed)
        self.artefacts = artefacts
        self.spike_rng = np.random.default_rng([scenario.seed, 77])
        nominal = self.clean.beam_angles_rad
        self.true_rad = true_angles_rad(nominal, artefacts.sound_speed_error_mps)
        c = NOMINAL_SOUND_SPEED_MPS
        self.range_scale = (c + artefacts.sound_speed_error_mps) / c

    def ping(self, north_m: float, east_m: float, depth_m: float,
             heading_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Soundings (K, 3) of one ping as the sonar places them, and which are spikes."""
        origin = np.array([north_m, east_m, depth_m])
        nominal = self.clean.directions(heading_rad)
        really = fan(self.true_rad, heading_rad)
        r = self.world.cast(origin, really, self.spec.max_range)
        hit = np.isfinite(r)
        r = r[hit] + self.clean.rng.normal(0.0, self.spec.noise, size=int(hit.sum()))
        # The sonar turns travel time into range with its own sound speed, and places the
        # return along the beam it believes it steered.
        r = r * self.range_scale
        spike = self.spike_rng.random(len(r)) < self.artefacts.outliers
        r[spike] = self.spike_rng.uniform(0.0, self.spec.max_range, int(spike.sum()))
        return origin[None, :] + r[:, None] * nominal[hit], spike


def lane_survey(scenario: Scenario, artefacts: Artefacts = Artefacts(),
                world: World | None = None) -> Survey:
    """Every lane the survey does not skip, flown straight at the survey depth and pinging at
    the multibeam's rate (no turns, no sonar-off window), through the artefact sonar."""
    sv = scenario.survey
    pieces = lane_pieces(sv.area, sv.lane_spacing, math.radians(sv.lane_heading))
    sonar = ArtefactSonar(scenario, artefacts, world)
    spacing_m = scenario.vehicle.speed / scenario.multibeam.rate
    pts, spikes = [], []
    for k in range(len(pieces)):
        if k in sv.skip_lanes:
            continue
        for a, b in pieces[k]:
            length = math.hypot(b[0] - a[0], b[1] - a[1])
            heading = math.atan2(b[1] - a[1], b[0] - a[0])
            for s in np.arange(0.0, length + spacing_m / 2, spacing_m):
                f = s / max(length, 1e-9)
                p, bad = sonar.ping(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]),
                                    sv.depth, heading)
                pts.append(p.astype(np.float32))
                spikes.append(bad)
    return Survey(np.concatenate(pts), np.concatenate(spikes))


def cropped(scenario: Scenario, north_m: float = 90.0, east_m: float = 110.0) -> Scenario:
    """The same world over a smaller box from its corner, for quick tests: no sonar-off
    window, the middle lane skipped when the world skips one (so that a gap is left between
    flown lanes), and its targets moved into the box (their centres scaled to it, as far from
    its edges as from the world's), those that would come nearer than TARGET_SPACING_M to
    one kept before them left out."""
    area = [(0.0, 0.0), (0.0, east_m), (north_m, east_m), (north_m, 0.0)]
    sv = scenario.survey
    lanes = len(lane_pieces(area, sv.lane_spacing, math.radians(sv.lane_heading)))
    skip = [lanes // 2] if sv.skip_lanes and lanes > 2 else []
    survey = sv.model_copy(update={"area": area, "skip_lanes": skip, "sonar_off": []})
    full = np.asarray(sv.area, float)
    lo, span = full.min(axis=0), np.ptp(full, axis=0)
    edge = np.array([EDGE_M, EDGE_M])
    scale = (np.array([north_m, east_m]) - 2 * edge) / np.maximum(span - 2 * edge, 1e-9)
    targets: list = []
    for t in scenario.targets:
        centre = tuple(float(x) for x in edge + (np.asarray(t.center) - lo - edge) * scale)
        if all(math.dist(centre, k.center) >= TARGET_SPACING_M for k in targets):
            targets.append(t.model_copy(update={"center": centre}))
    return scenario.model_copy(update={"survey": survey, "targets": targets})


def detected(w: Scenario, soundings: np.ndarray) -> tuple[Findings, np.ndarray, float]:
    """What the detector finds, as the service runs it; its gap cells (rows, cols); and the
    wall seconds of the update (the keeping of the soundings left out)."""
    ins = w.inspection
    d = Detection(w.survey.area, ins.gap_cell, ins.min_target_height, ins.min_soundings,
                  ping_spacing=w.vehicle.speed / w.multibeam.rate, seed=w.seed)
    d.add(soundings)
    t0 = time.perf_counter()
    found = d.update()
    took = time.perf_counter() - t0
    cn, ce = d.grid.centres()
    gap = np.zeros(cn.shape, dtype=bool)
    for g in found.gaps:
        gap |= contains(np.asarray(g.polygon_m), cn, ce)
    return found, gap, took


def matched(w: Scenario, found: Findings) -> tuple[list[bool], int]:
    """Which of the world's targets a found one sits on, and how many found ones sit on none."""
    used, hit = set(), []
    for t in w.targets:
        reach = (0.5 * math.hypot(t.size[0], t.size[1]) if isinstance(t, BoxTarget)
                 else t.radius)
        near = [(math.dist(d.center_m, t.center), k) for k, d in enumerate(found.targets)]
        ok = bool(near) and min(near)[0] <= CENTRE_TOL_M + reach
        if ok:
            used.add(min(near)[1])
        hit.append(ok)
    return hit, len(found.targets) - len(used)
