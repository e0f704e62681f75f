"""The planner's entry point (design 4.5): checks the query, runs RRT* within the budget, then
smooths the result, and returns a path the vehicle can fly, or a PlanError with a reason.
Degrees appear only here, in the start and goal headings.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from schemas.bathymetry import BathymetryModel
from schemas.planning import Obstacle
from services.planner import smoothing
from services.planner.dubins import airplane_length_scalar
from services.planner.problem import (
    GOAL_INVALID,
    INVALID_REQUEST,
    NO_PATH,
    START_INVALID,
    Budget,
    MotionLimits,
    PlanError,
    Query,
    state,
)
from services.planner.rrt_star import RRTStar, Solution
from services.planner.space import StateSpace
from services.planner.validity import Validity

CHECK_STEP_M = 0.5  # edges are checked at this spacing; the path keeps every second point
DEPTH_PAD_M = 10.0  # sampled depths reach this far beyond the start's and goal's
SEARCH_PAD_TURNS = 4.0  # sampled positions reach this many turn radii beyond start and goal,
SEARCH_PAD_SHARE = 0.3  # or this share of the distance between them, whichever is more


@dataclass
class PlanResult:
    """A flyable path and how it was made.

    path: (M, 3) [north, east, depth] from start to goal, points no more than 1 m apart.
    length: m. stage: "rrt_star" or "smoothed". timings: s per stage. note: why the smoothed
    path was not used, if it was not. headings: directions of the first and last segments,
    degrees clockwise from north (within a 1 m chord's angle of the start and goal headings).
    """

    path: np.ndarray
    length: float
    stage: str
    timings: dict[str, float]
    note: str
    headings: tuple[float, float]
    rrt_path: np.ndarray  # the search's own path, whether or not the smoothed one was used
    rrt_length: float
    optimum: float  # the Dubins-airplane length from start to goal: no path is shorter
    stats: dict[str, float] = field(default_factory=dict)


def _seabed(seabed: BathymetryModel | float | None) -> BathymetryModel | None:
    """The seabed model; a number is a flat seabed at that depth."""
    if seabed is None or isinstance(seabed, BathymetryModel):
        return seabed
    depth = float(seabed)
    if not math.isfinite(depth):
        raise PlanError(INVALID_REQUEST, "a flat seabed needs a finite depth")
    return BathymetryModel(t_s=0.0, origin_m=(-1e7, -1e7), cell_m=2e7,
                           planes=np.array([[[depth, 0.0, 0.0]]]))


def _search_box(query: Query, validity: Validity) -> tuple[np.ndarray, np.ndarray]:
    """Where RRT* samples: around start and goal (or within the area), from a layer clear of
    the whole seabed and of every obstacle's top down to below start and goal."""
    ends = np.vstack([query.start[:3], query.goal[:3]])
    apart = float(np.linalg.norm(ends[1, :2] - ends[0, :2]))
    # Room to turn, and to go round a hill or an obstacle as wide as a good part of the way.
    pad = max(SEARCH_PAD_TURNS * query.limits.min_turn_radius_m, SEARCH_PAD_SHARE * apart)
    lo = np.append(ends.min(axis=0)[:2] - pad, ends[:, 2].min() - DEPTH_PAD_M)
    hi = np.append(ends.max(axis=0)[:2] + pad, ends[:, 2].max() + DEPTH_PAD_M)
    if validity.area is not None:
        lo[:2] = np.maximum(lo[:2], validity.area.min(axis=0))
        hi[:2] = np.minimum(hi[:2], validity.area.max(axis=0))
    if validity.seabed is not None:  # room to pass over the highest seabed in the box
        gn, ge = np.meshgrid(np.linspace(lo[0], hi[0], 64), np.linspace(lo[1], hi[1], 64))
        top = float(validity.seabed_depth(gn, ge).min()) - validity.min_altitude_m
        lo[2] = min(lo[2], top - DEPTH_PAD_M)
    for box in validity.boxes:  # room to pass over (or under) an obstacle
        lo[2] = min(lo[2], box.top_m - DEPTH_PAD_M)
        hi[2] = max(hi[2], box.bottom_m + DEPTH_PAD_M)
    lo[2] = max(lo[2], validity.min_depth_m)
    hi[2] = min(hi[2], validity.max_depth_m)
    return lo, hi


def _describe(problems: list[str]) -> str:
    return "; ".join(problems)


def plan(start: Sequence[float], goal: Sequence[float], speed: float = 1.5,
         min_turn_radius: float = 15.0, max_vertical_speed: float = 0.3, budget_s: float = 1.0,
         seed: int = 0, *, seabed: BathymetryModel | float | None = None,
         obstacles: Sequence[Obstacle] = (), min_altitude: float = 0.0,
         max_depth: float | None = None, area: Sequence[Sequence[float]] | None = None,
         smooth: bool = True, margin: float = 2.0, min_depth: float = 0.0,
         smooth_time_s: float | None = 2.0, iterations: int | None = None) -> PlanResult:
    """Plan a flyable 3D path from start to goal, each (north m, east m, depth m, heading deg).

    speed (m/s), min_turn_radius (m), max_vertical_speed (m/s): the vehicle. budget_s: wall
    time for the search; seed: its random generator. seabed: a BathymetryModel, a flat depth
    (m) or None (no seabed); min_altitude (m) above it. obstacles: boxes kept `margin` (m)
    away. max_depth, min_depth (m); area: polygon [[north, east], ...] the path stays in.
    smooth: run the smoother (building and solving its program get at most smooth_time_s;
    None: no time limit, IPOPT's iteration limit alone). iterations: instead of budget_s, the
    search draws this many samples, however long it takes (the same path on any machine,
    however busy: tests and benchmarks).
    Raises PlanError with reason invalid_request, start_invalid, goal_invalid or no_path.
    """
    started = time.perf_counter()
    query, validity = _checked_query(
        start, goal, speed=speed, min_turn_radius=min_turn_radius,
        max_vertical_speed=max_vertical_speed, min_altitude=min_altitude, max_depth=max_depth,
        min_depth=min_depth, budget_s=budget_s, seed=seed, margin=margin, seabed=seabed,
        obstacles=obstacles, area=area)
    s, g, limits = query.start, query.goal, query.limits
    # The search flies a hair under the steepest slope: a 1 m chord of a climbing turn is
    # shorter than the arc, so its slope is higher by a factor of about 1 + (1/R)^2 / 24.
    derate = 1.0 - max(1e-4, (1.0 / limits.min_turn_radius_m) ** 2 / 12.0)
    space = StateSpace(limits.min_turn_radius_m, math.asin(derate * limits.max_slope))
    optimum = airplane_length_scalar(s, g, limits.min_turn_radius_m, limits.gamma_max_rad)
    if optimum <= 1e-9:  # the vehicle is already there, heading and all
        timings = {"prepare": time.perf_counter() - started, "total": time.perf_counter() - started}
        points = np.vstack([s[:3], g[:3]])
        return PlanResult(points, 0.0, "rrt_star", timings, "start and goal are the same pose",
                          (math.degrees(s[3]), math.degrees(g[3])), points, 0.0, 0.0, {})
    lo, hi = _search_box(query, validity)
    rrt = RRTStar(space, validity, s, g, lo, hi, np.random.default_rng(query.budget.seed),
                  check_step_m=CHECK_STEP_M)
    prepared = time.perf_counter()
    if iterations is not None and not (isinstance(iterations, int) and iterations > 0):
        raise PlanError(INVALID_REQUEST, "iterations must be a positive integer")
    solution = rrt.solve(query.budget.time_s, iterations)
    searched = time.perf_counter()
    if solution is None:
        within = f"{budget_s:g} s" if iterations is None else f"{iterations} samples"
        raise PlanError(NO_PATH, f"no path found within {within}")
    rrt_points = _polyline(rrt, solution)
    problems = smoothing.check_path(rrt_points, s, g, limits, validity)
    if problems:  # cannot happen for checked edges; refuse rather than return a bad path
        raise PlanError(NO_PATH, "the search's path failed its checks: " + _describe(problems))
    timings = {"prepare": prepared - started, "rrt_star": searched - prepared}
    stage, note, points = _smoothed(rrt_points, solution, query, validity, smooth,
                                    smooth_time_s, timings, searched)
    d0, d1 = points[1] - points[0], points[-1] - points[-2]
    headings = (math.degrees(math.atan2(d0[1], d0[0])), math.degrees(math.atan2(d1[1], d1[0])))
    timings["total"] = time.perf_counter() - started
    stats = {"iterations": solution.iterations, "vertices": solution.vertices,
             "first_solution_s": solution.first_solution_s, "improvements": solution.improvements,
             "edge_checks": rrt.edge_checks, "optimal": float(solution.optimal)}
    return PlanResult(points, _length(points), stage, timings, note, headings, rrt_points,
                      _length(rrt_points), optimum, stats)


def _checked_query(start: Sequence[float], goal: Sequence[float], *, speed: float,
                   min_turn_radius: float, max_vertical_speed: float, min_altitude: float,
                   max_depth: float | None, min_depth: float, budget_s: float, seed: int,
                   margin: float, seabed: BathymetryModel | float | None,
                   obstacles: Sequence[Obstacle], area: Sequence[Sequence[float]] | None,
                   ) -> tuple[Query, Validity]:
    """The query in radians and what is valid where; PlanError if either is not sound, or
    the start or the goal is not valid."""
    s = state(start, "start")
    g = state(goal, "goal")
    s[3], g[3] = math.radians(s[3]), math.radians(g[3])
    if not (isinstance(seed, int | np.integer) and seed >= 0):
        raise PlanError(INVALID_REQUEST, "seed must be a non-negative integer")
    if not math.isfinite(margin) or margin < 0:
        raise PlanError(INVALID_REQUEST, "margin must be >= 0")
    limits = MotionLimits(float(speed), float(min_turn_radius), float(max_vertical_speed),
                    float(min_altitude), math.inf if max_depth is None else float(max_depth),
                    float(min_depth))
    query = Query(s, g, limits, Budget(float(budget_s), int(seed)))
    try:
        boxes = tuple(ob if isinstance(ob, Obstacle) else Obstacle.model_validate(ob)
                      for ob in obstacles)
        validity = Validity(min_depth_m=limits.min_depth_m, max_depth_m=limits.max_depth_m,
                            min_altitude_m=limits.min_altitude_m, seabed=_seabed(seabed),
                            obstacles=boxes, margin_m=margin, area=area)
    except (TypeError, ValueError) as exc:  # pydantic's ValidationError is a ValueError
        raise PlanError(INVALID_REQUEST, str(exc)[:300]) from exc
    for name, x, reason in (("start", s, START_INVALID), ("goal", g, GOAL_INVALID)):
        problems = validity.problems(x[None, :3])
        if problems:
            raise PlanError(reason, f"the {name} is {_describe(problems)}")
    return query, validity


def _smoothed(points: np.ndarray, solution: Solution, query: Query, validity: Validity,
              smooth: bool, smooth_time_s: float | None, timings: dict[str, float],
              searched: float) -> tuple[str, str, np.ndarray]:
    """The stage, the note and the points of the answer: the search's path smoothed when
    smoothing is asked for, could help and passes its checks, else the search's own. The
    smoothing's times go into `timings` ("smoothing": since the search ended, at `searched`)."""
    if not smooth:
        return "rrt_star", "smoothing not requested", points
    if solution.optimal:
        # The Dubins-airplane path itself: no path is shorter, and its slope is constant.
        return ("rrt_star", "the search's path is the Dubins-airplane optimum; nothing to smooth",
                points)
    result = smoothing.smooth(points, query.start, query.goal, query.limits, validity,
                              time_limit_s=smooth_time_s)
    timings["smoothing"] = time.perf_counter() - searched
    timings["smoothing_build"], timings["smoothing_solve"] = result.build_s, result.solve_s
    if result.points is not None:
        return "smoothed", "", result.points
    return "rrt_star", result.note, points


def _length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _polyline(rrt: RRTStar, solution: Solution) -> np.ndarray:
    """The solution's edges as points: every second checked sample, so <= 1 m apart."""
    parts = [rrt.edge_points(edge)[::2, :3] for edge in solution.edges]
    pts = np.vstack([parts[0]] + [p[1:] for p in parts[1:]])
    # Edges of (near) zero length would repeat a point.
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = pts[keep]
    if len(pts) < 2:
        pts = np.vstack([pts[0], pts[0]])
    return pts
