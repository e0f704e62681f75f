"""Targets: soundings standing above their seabed plane, clustered into objects and boxed.

A cluster is a connected component of the graph linking candidate soundings closer than a link
distance; each object gets the minimum-area rectangle around it (Shapely's oriented envelope).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree

# A target must hold at least this many soundings. False echoes (spikes, fish, bubbles) come
# alone or in small bunches of two or three. A lone one is dropped before clustering (see
# cluster); two bunches can meet by chance (with dozens of them over a hectare, one survey in a
# few has such a pair within a link distance), so a target must outnumber two bunches: 8.
# Three meeting is a coincidence of order (bunch density x pi link^2)^2, under 1e-6 per bunch.
# Meanwhile the smallest object worth a pass, the paper's 2 m cylinder (3 m^2 of top), gets 13
# or more anywhere between lanes 70 m apart at 35 m altitude (4 per m^2 under a lane, 2 from
# each of the two lanes midway), about 30 with its walls seen from the side.
MIN_TARGET_POINTS = 8


@dataclass(frozen=True)
class TargetBox:
    """One object: its oriented box in the horizontal, its height and its soundings."""

    center_ne_m: tuple[float, float]
    length_m: float
    width_m: float
    height_m: float  # highest sounding above its local seabed plane
    yaw_rad: float  # heading of the long axis, clockwise from north, in [0, pi)
    top_depth_m: float  # depth of its shallowest sounding
    points: int
    median_height_m: float = 0.0  # of its soundings above the seabed
    upper_height_m: float = 0.0  # the 90th percentile of those heights


@dataclass(frozen=True)
class OrientedRect:
    """An oriented rectangle: centre, unit axes u and v (v = u turned 90 deg), half sides."""

    centre: np.ndarray  # [n, e]
    u: np.ndarray
    v: np.ndarray
    half_u: float
    half_v: float


def min_area_rect(ne: np.ndarray) -> OrientedRect:
    """Minimum-area rectangle around points (K, 2) of [north, east]; for points in a line, the
    segment they span (zero width), and for one point, that point."""
    pts = np.asarray(ne, dtype=np.float64)
    # About the mean, so that GEOS works on small numbers wherever the survey lies.
    mean = pts.mean(axis=0)
    rel = pts - mean
    if len(rel) > 8:  # the rectangle depends on the hull only: GEOS gets a few points
        try:
            rel = rel[ConvexHull(rel).vertices]
        except QhullError:  # all in a line (or one point): GEOS handles those
            pass
    box = shapely.oriented_envelope(shapely.multipoints(rel))
    corners = shapely.get_coordinates(box)
    if len(corners) < 2:
        return OrientedRect(mean + corners[0], np.array([1.0, 0.0]), np.array([0.0, 1.0]), 0.0, 0.0)
    side = corners[1] - corners[0]
    length = float(np.linalg.norm(side))
    u = side / length
    v = np.array([-u[1], u[0]])
    if len(corners) < 5:  # the segment
        return OrientedRect(mean + 0.5 * (corners[0] + corners[1]), u, v, 0.5 * length, 0.0)
    # The ring's first three corners: its centre is halfway along the diagonal.
    return OrientedRect(mean + 0.5 * (corners[0] + corners[2]), u, v, 0.5 * length,
                0.5 * float(np.linalg.norm(corners[2] - corners[1])))


def sampling_steps(ne: np.ndarray, rect: OrientedRect, neighbours: int = 12) -> tuple[float, float]:
    """How far apart a target's soundings fall along its rectangle's axes u and v, in m.

    For each sounding, the nearest of its neighbours lying within 45 deg of the axis (either
    way) gives a step along it; the median over the soundings is the step. A lattice of pings
    a apart along track and beams b apart across it gives a along track and b across it, and
    the spacing of the lattice's rows along a diagonal axis. inf where no neighbour lies that
    way (a target seen as one line of soundings).
    """
    pts = np.asarray(ne, dtype=np.float64)
    k = min(neighbours + 1, len(pts))
    if k < 2:
        return np.inf, np.inf
    _, nearest = cKDTree(pts).query(pts, k=k)
    d = pts[nearest[:, 1:]] - pts[:, None, :]  # (K, k-1, 2): to each neighbour
    steps = []
    for axis, other in ((rect.u, rect.v), (rect.v, rect.u)):
        along, across = np.abs(d @ axis), np.abs(d @ other)
        step = np.where((along > 1e-6) & (across <= along), along, np.inf).min(axis=1)
        step = step[np.isfinite(step)]
        steps.append(float(np.median(step)) if len(step) else np.inf)
    return steps[0], steps[1]


def grow_to_seabed(rect: OrientedRect, lower_ne: np.ndarray, reach_m: float,
                   step_u_m: float = np.inf, step_v_m: float = np.inf) -> OrientedRect:
    """Move each side of a cluster's rectangle halfway to where the target's edge may lie.

    The hull of a target's soundings falls short of its outline by up to one sounding spacing
    on each side (0.75 m between pings at 1.5 m/s and 2 Hz, a third of a 2 m cylinder). The
    true edge lies beyond the last sounding on the target, and before both the first one off
    it (seabed, or low on a wall) and the place one step of the target's own sampling further
    (step_u_m, step_v_m along the axes; see sampling_steps), where the next beam would have
    hit the target had it gone on. The midpoint is the unbiased guess. The second bound
    matters under the keel: a beam that just misses a tall target's edge falls to the seabed
    well beyond it, so the first sounding off the target can lie two or three steps out.
    Only those lower soundings that face the middle half of the side and are nearer than
    reach_m count (towards its ends a round object's outline has already turned away, and the
    seabed there lies right against the rectangle); a side with none (an acoustic shadow)
    stays where it is.
    """
    rel = np.asarray(lower_ne, float) - rect.centre
    pu, pv = rel @ rect.u, rel @ rect.v
    grow = []
    for p, q, half, half_q, step in ((pu, pv, rect.half_u, rect.half_v, step_u_m),
                                     (-pu, pv, rect.half_u, rect.half_v, step_u_m),
                                     (pv, pu, rect.half_v, rect.half_u, step_v_m),
                                     (-pv, pu, rect.half_v, rect.half_u, step_v_m)):
        d = p - half
        facing = (d > 0) & (d < reach_m) & (np.abs(q) <= 0.5 * half_q)
        grow.append(0.5 * min(float(d[facing].min()), step) if facing.any() else 0.0)
    up, um, vp, vm = grow
    centre = rect.centre + 0.5 * (up - um) * rect.u + 0.5 * (vp - vm) * rect.v
    return OrientedRect(centre, rect.u, rect.v, rect.half_u + 0.5 * (up + um),
                rect.half_v + 0.5 * (vp + vm))


def rect_size_yaw(rect: OrientedRect) -> tuple[float, float, float]:
    """(length, width, yaw_rad): length >= width, yaw the heading of the length axis in [0, pi)."""
    a, b = 2 * rect.half_u, 2 * rect.half_v
    axis = rect.u if a >= b else rect.v
    yaw = float(np.arctan2(axis[1], axis[0]) % np.pi)
    if yaw >= np.pi:  # the modulo can round up to pi itself
        yaw = 0.0
    return max(a, b), min(a, b), yaw


def cluster(xyz: np.ndarray, link_m: float) -> np.ndarray:
    """Label (K,) of each point (K, 3) [north, east, depth]; -1 for an isolated one.

    Points with fewer than two others within link_m in 3D are dropped first: a false echo
    hangs alone in the water, while every sounding on a target's top or walls has neighbours
    on the same surface. The rest are linked in plan view (connected components of the link_m
    graph on [north, east]), so that a wall sampled sparsely in depth still joins its top.
    """
    k = len(xyz)
    labels = np.full(k, -1, dtype=np.int64)
    if k == 0:
        return labels
    crowd = cKDTree(xyz).query_ball_point(xyz, link_m, return_length=True)
    keep = np.flatnonzero(crowd >= 3)
    if not len(keep):
        return labels
    pairs = cKDTree(xyz[keep, :2]).query_pairs(link_m, output_type="ndarray")
    m = len(keep)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), (m, m))
    _, labels[keep] = connected_components(graph, directed=False)
    return labels


# surroundings(centre, radius): [north, east] (K, 2) and height above the seabed (K,) of every
# sounding within radius of a point, target or not.
Surroundings = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]]


def find_targets(
    ne: np.ndarray,
    depth_m: np.ndarray,
    height_m: np.ndarray,
    min_height_m: float,
    link_m: float,
    surroundings: Surroundings | None = None,
    min_points: int = MIN_TARGET_POINTS,
    members: list[np.ndarray] | None = None,
) -> list[TargetBox]:
    """Objects among candidate soundings (those above the lower of the two thresholds).

    A cluster is a target when it holds at least min_points soundings and its highest stands
    more than min_height_m above the seabed. The lower threshold only lets a target keep the
    soundings of its rim and walls that noise put just under min_height_m. Largest first.

    The box is drawn around the cluster's upper half (soundings at least half as high as its
    top): lower down, a wall is only hit by the outermost beams of a far lane, whose range
    noise is mostly horizontal and would widen the box. With `surroundings` it is then grown
    halfway to the lower soundings around it (see grow_to_seabed). A `members` list is given
    each box's soundings (indices into the inputs), in the boxes' order.
    """
    xyz = np.column_stack([ne, depth_m])
    labels = cluster(xyz, link_m)
    member = np.flatnonzero(labels >= 0)
    if not len(member):
        return []
    lab = labels[member]
    sizes = np.bincount(lab)
    tallest = np.full(len(sizes), -np.inf)
    np.maximum.at(tallest, lab, height_m[member])
    keep = np.flatnonzero((sizes >= min_points) & (tallest > min_height_m))
    order = member[np.argsort(lab, kind="stable")]
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    out, held = [], []
    for lab in keep:
        idx = order[starts[lab] : starts[lab] + sizes[lab]]
        # Half of a robust top height: the 90th percentile, not a noise spike.
        half = 0.5 * float(np.percentile(height_m[idx], 90))
        upper = idx[height_m[idx] >= half]
        boxed = ne[upper if len(upper) >= 3 else idx]
        rect = min_area_rect(boxed)
        if surroundings is not None:
            near_ne, near_h = surroundings(
                rect.centre, float(np.hypot(rect.half_u, rect.half_v)) + link_m
            )
            rect = grow_to_seabed(rect, near_ne[near_h < half], link_m,
                                  *sampling_steps(boxed, rect))
        length, width, yaw = rect_size_yaw(rect)
        out.append(
            TargetBox(
                center_ne_m=(float(rect.centre[0]), float(rect.centre[1])),
                length_m=length,
                width_m=width,
                height_m=float(height_m[idx].max()),
                yaw_rad=yaw,
                top_depth_m=float(depth_m[idx].min()),
                points=int(sizes[lab]),
                median_height_m=float(np.median(height_m[idx])),
                upper_height_m=2.0 * half,
            )
        )
        held.append(idx)
    rank = sorted(range(len(out)), key=lambda k: -out[k].points)
    if members is not None:
        members.extend(held[k] for k in rank)
    return [out[k] for k in rank]
