"""Path smoothing: a CasADi Opti program, solved by IPOPT, that shortens and smooths a resampled
polyline of the RRT* path within the turn-radius, vertical-speed, seabed-clearance and obstacle
limits; its result is checked against every limit on the true models before it is used.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.ndimage import minimum_filter

from services.planner.problem import MotionLimits
from services.planner.validity import Validity

NODE_SPACING_M = 0.9  # nominal spacing of the decision points
MAX_SEGMENT_M = 1.0  # a hard bound, so the result needs no resampling to be <= 1 m apart
MIN_SEGMENT_M = 0.3  # keeps every segment's direction defined
# The program keeps a little inside each limit, so that the post-checks on the true models hold.
RADIUS_FACTOR = 1.0  # the program's turn radius over min_turn_radius (post-check: 0.95)
SLOPE_DERATE = 0.999
ALTITUDE_MARGIN_M = 0.5  # the interpolated seabed and the true one differ between grid nodes
AREA_MARGIN_M = 0.25
DEPTH_MARGIN_M = 0.05
END_RAMP = 0.1  # near start and goal the margins grow from nothing at this rate (m per m)
SMOOTH_WEIGHT = 0.02  # smoothness (squared changes of heading and slope) against length
# Obstacles are super-ellipsoids that contain the inflated box and lie within this much more.
BOX_SLACK_M = 0.5
# The objective grows with the number of points at this rate: IPOPT's tolerances are absolute,
# and this scale (measured) makes tol = 1e-4 stop within ~0.02% of the tight optimum, in a
# fraction of the iterations.
OBJECTIVE_PER_POINT = 0.03
MAX_GRID = 80  # seabed grid nodes per side: CasADi's B-spline fit grows fast with the grid
MAX_LONGER = 1.02  # a smoothed path more than 2% longer than the RRT* path is not an improvement
RADIUS_CHECK = 0.95  # post-check: three-point turn radius at least this times min_turn_radius
MIN_SOLVE_WALL_S = 0.05  # IPOPT is not started with less wall time than this left of the limit
IPOPT_OPTIONS = {
    "print_time": False,  # CasADi's timing table
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",  # IPOPT's banner
    "ipopt.max_iter": 300,
    "ipopt.tol": 1e-4,
    "ipopt.acceptable_tol": 1e-3,
    "ipopt.acceptable_iter": 5,
    # The start (the RRT* path) is feasible or nearly so and close to a good optimum: begin
    # with a small barrier parameter and decrease it monotonically (measured fastest here).
    "ipopt.mu_strategy": "monotone",
    "ipopt.mu_init": 1e-3,
}


@dataclass
class Smoothed:
    """The smoothed points (None when not used), why not, and where the time went (s)."""

    points: np.ndarray | None
    note: str
    build_s: float = 0.0
    solve_s: float = 0.0
    iterations: int = 0


def resample(points: np.ndarray, count: int) -> np.ndarray:
    """count + 1 points evenly spaced by 3D arc length along a polyline."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = np.linspace(0.0, s[-1], count + 1)
    return np.column_stack([np.interp(target, s, points[:, k]) for k in range(3)])


def turn_radii(points: np.ndarray) -> np.ndarray:
    """Horizontal radius of the circle through each three consecutive points (inf if straight)."""
    a, b, c = points[:-2, :2], points[1:-1, :2], points[2:, :2]
    ab, bc, ca_ = b - a, c - b, a - c
    cross = ab[:, 0] * bc[:, 1] - ab[:, 1] * bc[:, 0]
    prod = np.linalg.norm(ab, axis=1) * np.linalg.norm(bc, axis=1) * np.linalg.norm(ca_, axis=1)
    with np.errstate(divide="ignore", over="ignore"):
        return np.where(np.abs(cross) > 0, prod / (2.0 * np.abs(cross)), np.inf)


def check_path(points: np.ndarray, start: np.ndarray, goal: np.ndarray, limits: MotionLimits,
               validity: Validity) -> list[str]:
    """Every limit a polyline breaks, as phrases; empty when it is flyable.

    The first and last segments may differ from the end headings by as much as a 1 m chord
    of a minimum-radius turn does from its tangent.
    """
    found: list[str] = []
    heading_tol_rad = math.asin(min(1.0, MAX_SEGMENT_M / (2.0 * limits.min_turn_radius_m)))
    heading_tol_rad += 1e-6
    d = np.diff(points, axis=0)
    seg = np.linalg.norm(d, axis=1)
    if seg.max() > MAX_SEGMENT_M + 1e-9 or seg.min() <= 0.0:
        found.append("points not within (0, 1] m of each other")
    radii = turn_radii(points)
    if radii.size and radii.min() < RADIUS_CHECK * limits.min_turn_radius_m:
        found.append(f"turn radius {radii.min():.2f} m")
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.abs(d[:, 2]) / seg
    if np.nanmax(slope) > limits.max_slope + 1e-9:
        found.append(f"vertical speed {np.nanmax(slope) * limits.speed_mps:.4f} m/s")
    # The points and the middle of every segment.
    dense = np.vstack([points, 0.5 * (points[1:] + points[:-1])])
    found += validity.problems(dense)
    if np.abs(points[0] - start[:3]).max() > 1e-6 or np.abs(points[-1] - goal[:3]).max() > 1e-6:
        found.append("does not end at the start and goal positions")
    h0 = math.atan2(d[0, 1], d[0, 0])
    h1 = math.atan2(d[-1, 1], d[-1, 0])
    if abs(_wrap(h0 - start[3])) > heading_tol_rad or abs(_wrap(h1 - goal[3])) > heading_tol_rad:
        found.append("heading at an end")
    return found


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _seabed_interpolant(validity: Validity, lo: np.ndarray, hi: np.ndarray):
    """A smooth seabed-depth function over [lo, hi] (north, east), on the safe side.

    Each grid node holds the shallowest true seabed within one grid step of it, so the
    B-spline through the nodes stays above the piecewise-planar (possibly discontinuous) model.
    """
    extent = np.maximum(hi - lo, 1.0)
    cell = validity.seabed.cell_m if validity.seabed is not None else 5.0
    step = max(float(extent.max()) / (MAX_GRID - 1), min(cell / 2.0, 2.0))
    counts = np.maximum(np.ceil(extent / step).astype(int) + 1, 4)
    fine = [np.linspace(lo[k], lo[k] + (counts[k] - 1) * step, 2 * counts[k] - 1)
            for k in range(2)]
    gn, ge = np.meshgrid(fine[0], fine[1], indexing="ij")
    depth = minimum_filter(validity.seabed_depth(gn, ge), size=5, mode="nearest")[::2, ::2]
    grid = [fine[0][::2], fine[1][::2]]
    f = ca.interpolant("seabed", "bspline", grid, depth.ravel(order="F"))
    return f, grid


def _box_power(half_max_m: float) -> int:
    """Even power p of the super-ellipsoid ||(a/A, b/B, c/C)||_p >= 3^(1/p) around a box of
    half extents (A, B, C): it contains the box (||.||_p <= 3^(1/p) ||.||_inf) and lies within
    the box grown by BOX_SLACK_M (there ||.||_inf >= 1 + slack / max half extent)."""
    p = math.log(3.0) / math.log1p(BOX_SLACK_M / half_max_m)
    return max(6, 2 * math.ceil(p / 2.0))


def _convex_halfplanes(area: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Inward normals and offsets (n . p >= c) of a convex polygon; None if it is not convex."""
    keep = np.linalg.norm(np.roll(area, -1, axis=0) - area, axis=1) > 1e-9
    area = area[keep]  # repeated corners (a closed ring) have no edge between them
    k = len(area)
    edges = np.roll(area, -1, axis=0) - area
    cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(
        edges, -1, axis=0)[:, 0]
    if not (np.all(cross >= 0) or np.all(cross <= 0)) or k < 3:
        return None
    sign = 1.0 if cross.sum() > 0 else -1.0
    # For counter-clockwise corners (in north-east) the inside is to the left of each edge.
    normals = sign * np.column_stack([-edges[:, 1], edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, area)


def _unwrapped_headings(ref: np.ndarray, start_rad: float, goal_rad: float):
    """Segment headings of the reference, unwrapped from the start heading, and the goal
    heading on the same branch (so the program keeps the reference's number of turns)."""
    d = np.diff(ref, axis=0)
    psi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    psi += 2.0 * math.pi * round((start_rad - psi[0]) / (2.0 * math.pi))
    goal = goal_rad + 2.0 * math.pi * round((psi[-1] - goal_rad) / (2.0 * math.pi))
    return psi, goal


def smooth(points: np.ndarray, start: np.ndarray, goal: np.ndarray, limits: MotionLimits,
           validity: Validity, *, time_limit_s: float | None = 2.0) -> Smoothed:
    """Shorten and smooth a flyable polyline from start to goal.

    Decision variables: the inner points p_i (north, east, depth) of a polyline of N segments,
    and each segment's heading psi_i and horizontal length l_i, tied by
    p_{i+1} - p_i = (l_i cos psi_i, l_i sin psi_i, dz_i). In these terms every vehicle limit is
    linear: turn radius, |psi_{i+1} - psi_i| <= (l_i + l_{i+1}) / (2 R) (then the circle
    through three consecutive points has radius >= R); vertical speed, |dz_i| <= tan(gamma) l_i
    (|d depth / ds| <= sin(gamma)); spacing, l_i <= cos(gamma) (segments <= 1 m). The ends are
    fixed, and so are the first and last headings. Seabed clearance (a B-spline of the seabed),
    obstacles (super-ellipsoids around the inflated boxes) and a convex area (half-planes)
    constrain the points. Objective: length, plus a little squared change of heading and of
    slope from segment to segment.
    """
    started = time.perf_counter()
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    count = math.ceil(length / NODE_SPACING_M)
    if count < 4:
        return Smoothed(None, "path too short to smooth")
    prog = _Program(resample(points, count), start, goal, limits)
    prog.keep_in_depth_and_above_the_seabed(validity)
    prog.keep_off_the_boxes(validity, limits)
    prog.keep_in_the_area(validity)
    prog.minimise(length)
    # time_limit_s bounds the whole smoothing, so that a plan's reply is never later than the
    # search's budget plus this limit: IPOPT gets what the building has left of it.
    # None: no limit but IPOPT's iterations (the same answer on any machine).
    built = time.perf_counter()
    left_s = math.inf if time_limit_s is None else time_limit_s - (built - started)
    if left_s < MIN_SOLVE_WALL_S:
        return Smoothed(None, f"building the program took {built - started:.2f} s of the "
                        f"{time_limit_s:g} s limit", built - started, 0.0)
    prog.opti.solver("ipopt", IPOPT_OPTIONS | ({} if math.isinf(left_s)
                                               else {"ipopt.max_wall_time": float(left_s)}))
    try:
        sol = prog.opti.solve()
    except RuntimeError:
        stats = prog.opti.stats()
        return Smoothed(None, f"IPOPT failed: {stats.get('return_status', 'error')}",
                        built - started, time.perf_counter() - built,
                        int(stats.get("iter_count", 0)))
    solved = time.perf_counter()
    out = np.vstack([start[:3], np.asarray(sol.value(prog.x)).T.reshape(-1, 3), goal[:3]])
    result = Smoothed(None, "", built - started, solved - built,
                      int(sol.stats().get("iter_count", 0)))
    result.note = _refusal(out, length, start, goal, limits, validity)
    if not result.note:
        result.points = out
    return result


def _refusal(out: np.ndarray, length: float, start: np.ndarray, goal: np.ndarray,
             limits: MotionLimits, validity: Validity) -> str:
    """Why the smoothed path is not used (a limit broken on the true models, or no shorter
    than the search's), or "" when it is."""
    problems = check_path(out, start, goal, limits, validity)
    if problems:
        return "smoothed path failed its checks: " + "; ".join(problems)
    new_length = float(np.linalg.norm(np.diff(out, axis=0), axis=1).sum())
    if new_length > MAX_LONGER * length:
        return f"smoothing lengthened the path ({new_length:.1f} m vs {length:.1f} m)"
    return ""


class _Program:
    """The smoothing program as it is built, step by step (the order of its constraints is
    the order IPOPT sees them in): the variables and the vehicle's own limits first, on the
    reference `ref` (the search's path resampled, which is also the initial guess)."""

    def __init__(self, ref: np.ndarray, start: np.ndarray, goal: np.ndarray,
                 limits: MotionLimits) -> None:
        self.ref = ref
        count = self.count = len(ref) - 1
        self.n_free = count - 1
        r = self.r = RADIUS_FACTOR * limits.min_turn_radius_m
        tan_g = self.tan_g = math.tan(math.asin(SLOPE_DERATE * limits.max_slope))
        l_max = MAX_SEGMENT_M / math.sqrt(1.0 + tan_g * tan_g)  # then segments are <= 1 m in 3D
        self.ref_psi, goal_psi = _unwrapped_headings(ref, float(start[3]), float(goal[3]))

        opti = self.opti = ca.Opti()
        x = self.x = opti.variable(3, self.n_free)
        psi = self.psi = opti.variable(1, count)
        ell = self.ell = opti.variable(1, count)
        p = self.p = ca.horzcat(ca.DM(start[:3]), x, ca.DM(goal[:3]))
        d = self.d = p[:, 1:] - p[:, :-1]  # 3 x count
        opti.subject_to(d[0, :] == ell * ca.cos(psi))
        opti.subject_to(d[1, :] == ell * ca.sin(psi))
        opti.subject_to(opti.bounded(MIN_SEGMENT_M, ell, l_max))
        opti.subject_to(opti.bounded(-tan_g * ell, d[2, :], tan_g * ell))
        turn = self.turn = psi[1:] - psi[:-1]
        reach = (ell[:-1] + ell[1:]) / (2.0 * r)
        opti.subject_to(opti.bounded(-reach, turn, reach))
        opti.subject_to(psi[0] == float(start[3]))
        opti.subject_to(psi[count - 1] == goal_psi)

        # The points stay near the reference.
        self.pad = max(2.0 * limits.min_turn_radius_m, 20.0)
        lo = self.lo = ref[:, :2].min(axis=0) - self.pad
        hi = self.hi = ref[:, :2].max(axis=0) + self.pad
        opti.subject_to(opti.bounded(lo[0], x[0, :], hi[0]))
        opti.subject_to(opti.bounded(lo[1], x[1, :], hi[1]))
        # Each limit keeps a margin inside the true one. Start and goal may sit right at a
        # limit, so near them the margin is only what the reference has, growing with the
        # distance from the nearer end by END_RAMP (m per m, well under the steepest climb):
        # the program stays feasible there, and keeps its full margin everywhere else.
        self.inner = ref[1:-1]
        along = self.along = np.concatenate(
            [[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
        self.from_end = np.minimum(along, along[-1] - along)[1:-1]

    def keep_in_depth_and_above_the_seabed(self, validity: Validity) -> None:
        opti, x, inner, from_end = self.opti, self.x, self.inner, self.from_end
        z_lo = np.minimum(validity.min_depth_m + DEPTH_MARGIN_M,
                          inner[:, 2] + END_RAMP * from_end)
        opti.subject_to(x[2, :] >= ca.DM(z_lo).T)
        if math.isfinite(validity.max_depth_m):
            z_hi = np.maximum(validity.max_depth_m - DEPTH_MARGIN_M,
                              inner[:, 2] - END_RAMP * from_end)
            opti.subject_to(x[2, :] <= ca.DM(z_hi).T)
        if validity.seabed is not None:
            seabed, _ = _seabed_interpolant(validity, self.lo, self.hi)
            bed_ref = np.asarray(seabed(inner[:, :2].T)).ravel()
            need = np.minimum(validity.min_altitude_m + ALTITUDE_MARGIN_M,
                              bed_ref - inner[:, 2] + END_RAMP * from_end)
            bed = seabed.map(self.n_free)(x[:2, :])
            opti.subject_to(bed - x[2, :] >= ca.DM(need).T)

    def keep_off_the_boxes(self, validity: Validity, limits: MotionLimits) -> None:
        """Outside the super-ellipsoid of each obstacle near the corridor, at the points and
        the middle of every segment, as the post-check sees them."""
        ref, along = self.ref, self.along
        both = np.vstack([self.inner, 0.5 * (ref[1:] + ref[:-1])])
        for box in validity.boxes:
            if box.distance(ref).min() > self.pad + 3.0 * limits.min_turn_radius_m:
                continue
            half = np.array([box.half_length_m, box.half_width_m,
                             0.5 * (box.bottom_m - box.top_m)])
            power = _box_power(float(half.max()))
            centre = np.array([box.north_m, box.east_m, 0.5 * (box.top_m + box.bottom_m)])
            q = ca.horzcat(self.x, 0.5 * (self.p[:, 1:] + self.p[:, :-1]))
            both_from_end = np.concatenate([self.from_end,
                                            np.minimum(along[:-1], along[-1] - along[1:])])
            floor = np.minimum(3.0 ** (1.0 / power),
                               _box_norm(both.T, np, box, centre, half, power)
                               + END_RAMP * both_from_end / half.max())
            self.opti.subject_to(_box_norm(q, ca, box, centre, half, power) >= ca.DM(floor).T)

    def keep_in_the_area(self, validity: Validity) -> None:
        """Inside a convex area's half-planes; a non-convex area is left to the post-check."""
        if validity.area is None:
            return
        planes = _convex_halfplanes(validity.area)
        if planes is not None:
            normals, offsets = planes
            inside = normals @ self.inner[:, :2].T + END_RAMP * self.from_end  # (edges, points)
            floor = np.minimum(offsets[:, None] + AREA_MARGIN_M, inside)
            self.opti.subject_to(ca.DM(normals) @ self.x[:2, :] >= ca.DM(floor))

    def minimise(self, length: float) -> None:
        """Length, normalised by the reference's; smoothness terms scaled so that turning at
        the minimum radius, or swinging between full climb and full dive, costs about 1 per
        point. The reference is the initial guess."""
        count, d, ell, tan_g = self.count, self.d, self.ell, self.tan_g
        h = length / count
        j_length = ca.sum2(ca.sqrt(ell * ell + d[2, :] * d[2, :])) / length
        j_turn = ca.sumsqr(self.turn) * (self.r / h) ** 2 / count
        slope = d[2, :] / ell
        j_pitch = ca.sumsqr(slope[1:] - slope[:-1]) / (2.0 * tan_g) ** 2 / count
        self.opti.minimize(
            OBJECTIVE_PER_POINT * count * (j_length + SMOOTH_WEIGHT * (j_turn + j_pitch)))
        ref_d = np.diff(self.ref, axis=0)
        self.opti.set_initial(self.x, self.ref[1:-1].T)
        self.opti.set_initial(self.psi, self.ref_psi[None, :])
        self.opti.set_initial(
            ell, np.maximum(np.hypot(ref_d[:, 0], ref_d[:, 1]), MIN_SEGMENT_M)[None, :])


def _box_norm(pts, lib, box, centre: np.ndarray, half: np.ndarray, power: int):
    """||(along, across, up) / half||_p of points (3 x M) about a box, with numpy or CasADi."""
    dn, de = pts[0, :] - centre[0], pts[1, :] - centre[1]
    a = dn * box.cos_yaw + de * box.sin_yaw
    b = -dn * box.sin_yaw + de * box.cos_yaw
    c = pts[2, :] - centre[2]
    total = (a / half[0]) ** power + (b / half[1]) ** power + (c / half[2]) ** power
    return lib.power(total, 1.0 / power)
