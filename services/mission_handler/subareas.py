"""From what the detector found to what the vehicle must fly: inspection passes and lanes.

A target is inspected by one straight pass along its long axis at `target_clearance` above
its highest point, long enough to be level and on line before the target and after it. A gap
is filled with lanes at the survey depth along its length (across its narrowest width),
spaced from the swath width at the altitude there (the shallowest seabed under the gap, so
the narrowest swath), so that the swaths overlap across the whole gap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity

from schemas.bathymetry import BathymetryModel
from schemas.detection import CoverageGap, DetectedTarget
from schemas.geometry import as_polygon, narrowest_direction, sample_inside
from schemas.mission import MissionSpec, SubareaState

Point3 = tuple[float, float, float]

MIN_DEPTH_M = 1.0  # never plan a pass shallower than this
LANE_OVERLAP = 0.2  # of the swath width, between neighbouring fill lanes
EDGE_MARGIN_M = 5.0  # lanes reach this far past a gap's ends
# A sighting line keeps the target at half the swath's half-width (about 40 degrees off nadir
# for a 120-degree swath): seen from the side, clear of the outer beams. It runs on past the
# target far enough that its far end is in the swath before the follower calls the line done
# (up to its acceptance radius early), even when the box found grows or moves by metres.
SIGHT_SWATH_SHARE = 0.5
SIGHT_PAST_M = 20.0


@dataclass(frozen=True)
class Subarea:
    """Something to fly: one or more straight lines, in order."""

    label: str  # "inspect:<target id>", "sight:<target id>" or "fill:<gap id>"
    kind: str  # "inspect", "sight" or "fill"
    ref_id: int
    lines: tuple[tuple[Point3, Point3], ...]

    @classmethod
    def of(cls, state: SubareaState) -> Subarea:
        return cls(state.label, state.kind, state.ref_id, tuple(state.lines))

    def as_state(self) -> SubareaState:
        """A pending subarea of the mission's checkpoint."""
        return SubareaState(label=self.label, kind=self.kind, ref_id=self.ref_id,
                            lines=list(self.lines))

    def reversed(self) -> Subarea:
        """The same lines flown from the other end: last first, each backwards."""
        return Subarea(self.label, self.kind, self.ref_id,
                       tuple((b, a) for a, b in reversed(self.lines)))

    @property
    def entry(self) -> Point3:
        return self.lines[0][0]

    @property
    def exit(self) -> Point3:
        return self.lines[-1][1]


def line_heading(line: tuple[Point3, Point3]) -> float:
    (n0, e0, _), (n1, e1, _) = line
    return math.atan2(e1 - e0, n1 - n0) % (2 * math.pi)


def lead_m(spec: MissionSpec) -> float:
    """Straight and level this far before and after what is being looked at: the vehicle's
    depth loop settles within a few of its turn radii."""
    return max(3.0 * spec.vehicle.min_turn_radius, 40.0)


def inspection(target: DetectedTarget, spec: MissionSpec) -> Subarea:
    depth = max(target.top_depth_m - spec.inspection.target_clearance, MIN_DEPTH_M)
    half = target.size_m[0] / 2 + lead_m(spec)
    dn, de = math.cos(target.yaw_rad), math.sin(target.yaw_rad)
    n, e = target.center_m
    a = (n - half * dn, e - half * de, depth)
    b = (n + half * dn, e + half * de, depth)
    return Subarea(f"inspect:{target.id}", "inspect", target.id, ((a, b),))


def pass_again(sub: Subarea, n: int) -> Subarea:
    """The `n`th pass of a target (`inspect:<id>.<n>`): made anew when the first did not run
    over it as it was later seen."""
    return Subarea(f"{sub.label}.{n}", sub.kind, sub.ref_id, sub.lines)


def sight_label(inspect_label: str) -> str:
    """The sighting that goes before an inspection pass."""
    return "sight:" + inspect_label.removeprefix("inspect:")


def pass_offset_m(sub: SubareaState, target: DetectedTarget) -> float:
    """How far a pass runs from a target's centre, horizontally: the centre as reported (in the
    survey's frame) moved into the frame the pass was made in (`shift_m`)."""
    (a, b), = sub.lines
    p = np.array(target.center_m) + np.array(sub.shift_m)
    a2, b2 = np.array(a[:2]), np.array(b[:2])
    ab = b2 - a2
    s = float(np.clip((p - a2) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a2 + s * ab)))


def sighting(sub: Subarea, target: DetectedTarget, spec: MissionSpec,
             toward: tuple[float, float]) -> Subarea:
    """A line beside an inspection pass, flown the other way before it, so that the swath sees
    the target again, well inside it, before the pass begins: at the pass's depth, offset to
    the side nearer `toward` (where the vehicle comes from) by half the swath's half-width
    there (at most two turn radii: then the turn into the pass is a plain U-turn), from the
    pass's lead before the target to well past it."""
    (a, b), = sub.lines
    depth = a[2]
    u = np.array([b[0] - a[0], b[1] - a[1]]) / max(math.dist(a[:2], b[:2]), 1e-9)
    v = np.array([-u[1], u[0]])
    centre = np.array(target.center_m)
    altitude = target.size_m[2] + spec.inspection.target_clearance
    half_swath = swath_width_m(altitude, spec.multibeam.swath) / 2
    offset = min(2.0 * spec.vehicle.min_turn_radius, SIGHT_SWATH_SHARE * half_swath)
    if float((np.asarray(toward) - centre) @ v) < 0:
        v = -v
    half = target.size_m[0] / 2
    start = centre + (half + lead_m(spec)) * u + offset * v
    end = centre - (half + SIGHT_PAST_M) * u + offset * v
    line = ((float(start[0]), float(start[1]), depth), (float(end[0]), float(end[1]), depth))
    return Subarea(sight_label(sub.label), "sight", target.id, (line,))


def aimed_gap(gap: CoverageGap, shift_m: tuple[float, float], widen_m: float) -> CoverageGap:
    """A gap where the navigation's drift has moved it (`shift_m`), grown on every side by
    `widen_m`, what the drift may still be off by: lanes over it cover the gap in truth."""
    poly = shapely.Polygon(gap.polygon_m)
    poly = shapely.affinity.translate(poly, shift_m[0], shift_m[1])
    if widen_m > 0:
        poly = poly.buffer(widen_m, join_style="mitre")
    ring = [(float(n), float(e)) for n, e in poly.exterior.coords[:-1]]
    return gap.model_copy(update={"polygon_m": ring, "area_m2": float(poly.area)})


def swath_width_m(altitude_m: float, swath_deg: float) -> float:
    return 2.0 * max(altitude_m, 0.0) * math.tan(math.radians(swath_deg) / 2)


def fill_lanes(gap: CoverageGap, spec: MissionSpec, bathymetry: BathymetryModel | None) -> Subarea:
    poly = as_polygon(gap.polygon_m)
    pts = sample_inside(poly, max(min(np.ptp(poly, axis=0).min() / 10, 2.0), 0.25))
    center = pts.mean(axis=0)
    # Lanes run across the gap's narrowest width, so that the fewest of them cover it.
    axis, _ = narrowest_direction(poly)
    across = np.array([-axis[1], axis[0]])
    along_c = (pts - center) @ axis
    across_c = (pts - center) @ across
    depth = spec.survey.depth
    if bathymetry is not None:
        seabed = float(np.min(bathymetry.depth_at(pts[:, 0], pts[:, 1])))
    else:  # no model: assume the shallowest the survey allowed
        seabed = depth + spec.vehicle.min_altitude
    swath = swath_width_m(seabed - depth, spec.multibeam.swath)
    spacing = max(swath * (1.0 - LANE_OVERLAP), 1.0)
    width = float(np.ptp(across_c)) if len(pts) > 1 else 0.0
    count = max(1, math.ceil(width / spacing - 1e-9))
    first = float(across_c.min()) + (width - (count - 1) * spacing) / 2
    lo = float(along_c.min()) - EDGE_MARGIN_M - lead_m(spec)
    hi = float(along_c.max()) + EDGE_MARGIN_M + lead_m(spec)
    lines = []
    for k in range(count):
        off = center + (first + k * spacing) * across
        a, b = off + lo * axis, off + hi * axis
        if k % 2:
            a, b = b, a
        lines.append(((float(a[0]), float(a[1]), depth), (float(b[0]), float(b[1]), depth)))
    return Subarea(f"fill:{gap.id}", "fill", gap.id, tuple(lines))


def subareas(targets: list[DetectedTarget], gaps: list[CoverageGap], spec: MissionSpec,
             bathymetry: BathymetryModel | None) -> list[Subarea]:
    return ([inspection(t, spec) for t in targets]
            + [fill_lanes(g, spec, bathymetry) for g in gaps])


def densify(a: Point3, b: Point3, spacing_m: float = 1.0) -> np.ndarray:
    """Points from a to b, no more than spacing_m apart."""
    n = max(2, math.ceil(math.dist(a, b) / spacing_m) + 1)
    return np.linspace(np.asarray(a, float), np.asarray(b, float), n)
