"""The 3D planner against OMPL's RRT* on its Dubins-airplane state space (OwenStateSpace).

    .venv/bin/python bench/planner.py [--free 20] [--scenes 6] [--budgets 0.25 1.0] [--seed 0]

The same queries, at the same wall-time budgets, for both: free space (a third each of low,
medium and high climbs) and scenes with a seabed hill and an obstacle between start and goal
(OMPL gets our validity checker as its Python state-validity callback, checked every 0.5 m as
ours is). Per planner and budget: success rate, median length over the Dubins-airplane
optimum (the closed form |dz|/sin(gamma) or sqrt(L^2 + dz^2), a lower bound for any path),
median time to the first solution, and limit violations found by this script's own checks on
the returned points (spacing <= 1 m, plan-view turn radius >= 0.95 R from three-point
circles, vertical speed, altitude, obstacles, end poses). Then the smoothing solve time, cold
(the first in the process) and warm, and how OMPL's Owen distance agrees with our closed form.
OMPL is imported here only.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ompl import base as ob  # noqa: E402
from ompl import geometric as og  # noqa: E402
from ompl import util as ou  # noqa: E402

from schemas.bathymetry import BathymetryModel  # noqa: E402
from schemas.planning import Obstacle  # noqa: E402
from services.planner import PlanError, plan  # noqa: E402
from services.planner.dubins import airplane_length, airplane_path  # noqa: E402
from services.planner.validity import Validity  # noqa: E402

SPEED, RADIUS, VSPEED = 1.5, 15.0, 0.3
GAMMA = math.asin(VSPEED / SPEED)
MIN_ALT, MARGIN = 5.0, 2.0
CHECK_STEP_M = 0.5


# -- queries ----------------------------------------------------------------------------------

def hill_seabed(center, height_m, width_m, base_m=70.0) -> BathymetryModel:
    """A grid of planes sampled from a Gaussian hill (depth and slope at each cell centre)."""
    cell, n, origin = 5.0, 160, (center[0] - 400.0, center[1] - 400.0)
    cn = origin[0] + (np.arange(n) + 0.5) * cell
    ce = origin[1] + (np.arange(n) + 0.5) * cell
    gn, ge = np.meshgrid(cn, ce, indexing="ij")
    bump = height_m * np.exp(-((gn - center[0]) ** 2 + (ge - center[1]) ** 2) / (2 * width_m**2))
    depth = base_m - bump
    d_north = bump * (gn - center[0]) / width_m**2
    d_east = bump * (ge - center[1]) / width_m**2
    return BathymetryModel(t_s=0.0, origin_m=origin, cell_m=cell,
                           planes=np.stack([depth, d_north, d_east], axis=-1))


def free_queries(count: int, rng: np.random.Generator) -> list[dict]:
    out = []
    for i in range(count):
        dist = rng.uniform(120, 400)
        bearing = rng.uniform(-math.pi, math.pi)
        goal_ne = dist * np.array([math.cos(bearing), math.sin(bearing)])
        # A third each: the climb fits (low), needs a longer path (medium), needs helices (high).
        factor = (0.5, 1.3, 3.0)[i % 3] * rng.uniform(0.8, 1.2)
        dz = min(factor * dist * math.tan(GAMMA), 140.0) * rng.choice([-1.0, 1.0])
        z0 = 80.0 - dz / 2
        start = (0.0, 0.0, z0, math.degrees(rng.uniform(-math.pi, math.pi)))
        goal = (*goal_ne, z0 + dz, math.degrees(rng.uniform(-math.pi, math.pi)))
        out.append({"name": f"free{i}", "start": start, "goal": goal, "kind": "free"})
    return out


def scene_queries(count: int, rng: np.random.Generator) -> list[dict]:
    out = []
    for i in range(count):
        bearing = rng.uniform(-math.pi, math.pi)
        dist = rng.uniform(180, 320)
        axis = np.array([math.cos(bearing), math.sin(bearing)])
        goal_ne = dist * axis
        seabed = hill_seabed(tuple(0.5 * goal_ne), rng.uniform(20, 35), rng.uniform(20, 40))
        centre = goal_ne * rng.uniform(0.3, 0.7)
        obstacles = [Obstacle(center_m=(float(centre[0]), float(centre[1])),
                              size_m=(float(rng.uniform(30, 60)), float(rng.uniform(5, 15))),
                              yaw_rad=bearing + math.pi / 2 + rng.uniform(-0.4, 0.4),
                              top_depth_m=float(rng.uniform(25, 45)), bottom_depth_m=70.0)]
        start = (0.0, 0.0, float(rng.uniform(50, 62)),
                 math.degrees(bearing + rng.uniform(-1.5, 1.5)))
        goal = (*goal_ne, float(rng.uniform(45, 62)),
                math.degrees(bearing + rng.uniform(-1.5, 1.5)))
        out.append({"name": f"scene{i}", "start": start, "goal": goal, "kind": "scene",
                    "seabed": seabed, "obstacles": obstacles})
    return out


def optimum(q: dict) -> float:
    s, g = np.array(q["start"], float), np.array(q["goal"], float)
    s[3], g[3] = math.radians(s[3]), math.radians(g[3])
    return float(airplane_length(s, g, RADIUS, GAMMA))


def validity_of(q: dict) -> Validity:
    return Validity(min_altitude_m=MIN_ALT if q.get("seabed") else 0.0, seabed=q.get("seabed"),
                    obstacles=q.get("obstacles", ()), margin_m=MARGIN)


# -- this script's own checks -----------------------------------------------------------------

def violations(points: np.ndarray, q: dict) -> list[str]:
    """The limits a returned path breaks, computed here from the points alone."""
    out = []
    s, g = np.array(q["start"], float), np.array(q["goal"], float)
    d = np.diff(points, axis=0)
    seg = np.linalg.norm(d, axis=1)
    if np.linalg.norm(points[0] - s[:3]) > 0.5 or np.linalg.norm(points[-1] - g[:3]) > 0.5:
        out.append("end position")
    for k, want in ((0, s[3]), (-1, g[3])):
        got = math.degrees(math.atan2(d[k, 1], d[k, 0]))
        if abs((got - want + 180) % 360 - 180) > 5:
            out.append("end heading")
    if seg.max() > 1.0 + 1e-9:
        out.append(f"spacing {seg.max():.2f} m")
    a, b, c = points[:-2, :2], points[1:-1, :2], points[2:, :2]
    area2 = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    prod = (np.linalg.norm(b - a, axis=1) * np.linalg.norm(c - b, axis=1)
            * np.linalg.norm(c - a, axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.where(area2 > 1e-12, prod / (2 * area2), np.inf)
        vspeed = np.abs(d[:, 2]) / seg * SPEED
    if radius.min() < 0.95 * RADIUS:
        out.append(f"turn radius {radius.min():.2f} m")
    if np.nanmax(vspeed) > VSPEED + 1e-3:
        out.append(f"vertical speed {np.nanmax(vspeed):.4f} m/s")
    if q.get("seabed") is not None:
        altitude = q["seabed"].depth_at(points[:, 0], points[:, 1]) - points[:, 2]
        if altitude.min() < MIN_ALT - 1e-9:
            out.append(f"altitude {altitude.min():.2f} m")
    for ob_ in q.get("obstacles", ()):
        cy, sy = math.cos(ob_.yaw_rad), math.sin(ob_.yaw_rad)
        dn, de = points[:, 0] - ob_.center_m[0], points[:, 1] - ob_.center_m[1]
        along, across = dn * cy + de * sy, -dn * sy + de * cy
        inside = ((np.abs(along) <= ob_.size_m[0] / 2 + MARGIN)
                  & (np.abs(across) <= ob_.size_m[1] / 2 + MARGIN)
                  & (points[:, 2] >= ob_.top_depth_m - MARGIN)
                  & (points[:, 2] <= ob_.bottom_depth_m + MARGIN))
        if inside.any():
            out.append("obstacle")
    return out


# -- the two planners -------------------------------------------------------------------------

def run_ours(q: dict, budget_s: float, seed: int) -> dict:
    try:
        r = plan(q["start"], q["goal"], SPEED, RADIUS, VSPEED, budget_s, seed,
                 seabed=q.get("seabed"), obstacles=q.get("obstacles", ()),
                 min_altitude=MIN_ALT if q.get("seabed") else 0.0, margin=MARGIN)
    except PlanError as exc:
        return {"ok": False, "reason": exc.reason}
    return {"ok": True, "length": r.length, "rrt_length": r.rrt_length, "stage": r.stage,
            "first_s": r.stats["first_solution_s"], "smoothing_s": r.timings.get("smoothing"),
            "violations": violations(r.path, q), "rrt_violations": violations(r.rrt_path, q),
            "note": r.note}


def search_box(q: dict) -> tuple[np.ndarray, np.ndarray]:
    """The region both planners sample, as plan() picks it: the start/goal box grown by
    max(4 R, 0.3 x their distance) and 10 m of depth, reaching up over the seabed's highest
    point and over (and under) obstacles."""
    ends = np.array([q["start"][:3], q["goal"][:3]], float)
    pad = max(4 * RADIUS, 0.3 * float(np.linalg.norm(ends[1, :2] - ends[0, :2])))
    lo = np.append(ends[:, :2].min(axis=0) - pad, ends[:, 2].min() - 10.0)
    hi = np.append(ends[:, :2].max(axis=0) + pad, ends[:, 2].max() + 10.0)
    if q.get("seabed") is not None:
        gn, ge = np.meshgrid(np.linspace(lo[0], hi[0], 64), np.linspace(lo[1], hi[1], 64))
        lo[2] = min(lo[2], float(q["seabed"].depth_at(gn, ge).min()) - MIN_ALT - 10.0)
    for ob_ in q.get("obstacles", ()):
        lo[2] = min(lo[2], ob_.top_depth_m - MARGIN - 10.0)
        hi[2] = max(hi[2], ob_.bottom_depth_m + MARGIN + 10.0)
    lo[2] = max(lo[2], 0.0)
    return lo, hi


def ompl_setup(q: dict):
    """SimpleSetup for RRTstar on OwenStateSpace over the same box, with our validity."""
    space = ob.OwenStateSpace(RADIUS, GAMMA)
    lo, hi = search_box(q)
    bounds = ob.RealVectorBounds(3)
    for k in range(3):
        bounds.setLow(k, float(lo[k]))
        bounds.setHigh(k, float(hi[k]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    if q["kind"] == "free":
        ss.setStateValidityChecker(ob.AllValidStateValidityChecker(si))
    else:
        validity = validity_of(q)

        def valid(state) -> bool:
            return bool(validity.valid_points(np.array([[state[0], state[1], state[2]]]))[0])

        ss.setStateValidityChecker(valid)
    si.setStateValidityCheckingResolution(CHECK_STEP_M / space.getMaximumExtent())

    def state(values):
        st = space.allocState()
        st[0], st[1], st[2] = float(values[0]), float(values[1]), float(values[2])
        st.setYaw(math.radians(values[3]))
        return st

    ss.setStartAndGoalStates(state(q["start"]), state(q["goal"]))
    planner = og.RRTstar(si)
    ss.setPlanner(planner)
    ss.setup()
    return ss, planner


def run_ompl(q: dict, budget_s: float) -> dict:
    ss, planner = ompl_setup(q)
    ss.solve(budget_s)
    if not ss.haveExactSolutionPath():
        return {"ok": False, "reason": "no exact solution"}
    path = ss.getSolutionPath()
    length = path.length()
    # OMPL spreads the states over the motions in proportion to their lengths: ask for more
    # than one a metre so that no gap is over 1 m.
    path.interpolate(math.ceil(length / 0.5) + 1)
    points = np.array([[s[0], s[1], s[2]] for s in path.getStates()])
    return {"ok": True, "length": length, "first_s": math.nan,
            "violations": violations(points, q), "iterations": planner.numIterations()}


def ompl_first_solution_s(q: dict, cap_s: float) -> float:
    """Wall time until OMPL's first exact solution: a separate run that stops there (its
    Python bindings take no solution callback; RRTstar's best cost turns finite)."""
    ss, planner = ompl_setup(q)
    started = time.perf_counter()
    found: list[float] = []

    def done() -> bool:
        if math.isfinite(planner.bestCost().value()):
            found.append(time.perf_counter() - started)
            return True
        return time.perf_counter() - started > cap_s

    started = time.perf_counter()
    ss.solve(ob.PlannerTerminationCondition(done))
    return found[0] if found else math.nan


# -- the report -------------------------------------------------------------------------------

def summarise(rows: list[dict], key: str = "length",
              bad_key: str = "violations") -> tuple[str, str, str, int]:
    ok = [r for r in rows if r["ok"]]
    success = f"{len(ok)}/{len(rows)}"
    ratio = f"{statistics.median(r[key] / r['optimum'] for r in ok):.3f}" if ok else "-"
    firsts = [r["first_s"] for r in ok if not math.isnan(r["first_s"])]
    first = f"{statistics.median(firsts) * 1e3:.1f}" if firsts else "-"
    bad = sum(1 for r in ok if r[bad_key])
    return success, ratio, first, bad


def owen_agreement(queries: list[dict]) -> str:
    """OMPL's Owen distance against our closed form on many random state pairs."""
    space = ob.OwenStateSpace(RADIUS, GAMMA)
    bounds = ob.RealVectorBounds(3)
    for k in range(3):
        bounds.setLow(k, -2000.0)
        bounds.setHigh(k, 2000.0)
    space.setBounds(bounds)
    rng = np.random.default_rng(1)
    agree = ompl_fails = differ = 0
    worst = 0.0
    for _ in range(600):
        span = rng.choice([60.0, 150.0, 400.0])
        q0 = np.r_[rng.uniform(-span, span, 2), rng.uniform(0, 80), rng.uniform(-math.pi, math.pi)]
        q1 = np.r_[rng.uniform(-span, span, 2), rng.uniform(0, 80), rng.uniform(-math.pi, math.pi)]
        a, b = space.allocState(), space.allocState()
        for st, qq in ((a, q0), (b, q1)):
            st[0], st[1], st[2] = float(qq[0]), float(qq[1]), float(qq[2])
            st.setYaw(float(qq[3]))
        d_ompl = space.distance(a, b)
        ours = airplane_path(q0, q1, RADIUS, GAMMA)
        if space.getPath(a, b) is None:
            ompl_fails += 1
        elif abs(d_ompl - ours.length_m) <= 1e-5 * ours.length_m:
            agree += 1
            worst = max(worst, abs(d_ompl - ours.length_m) / ours.length_m)
        else:
            differ += 1
    return (f"OMPL Owen distance vs ours on 600 random state pairs: {agree} agree (worst "
            f"relative difference {worst:.1e}), {differ} differ, {ompl_fails} where OMPL finds "
            f"no path (ours always returns one)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--free", type=int, default=18)
    ap.add_argument("--scenes", type=int, default=6)
    ap.add_argument("--budgets", type=float, nargs="+", default=[0.25, 1.0])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(args.seed + 1)
    rng = np.random.default_rng(args.seed)
    queries = free_queries(args.free, rng) + scene_queries(args.scenes, rng)
    for q in queries:
        q["optimum"] = optimum(q)
    results: dict[tuple[str, str, float], list[dict]] = {}
    smoothing_times: list[float] = []
    for budget in args.budgets:
        for i, q in enumerate(queries):
            ours = run_ours(q, budget, args.seed + i)
            if ours["ok"] and ours["smoothing_s"] is not None:
                smoothing_times.append(ours["smoothing_s"])
            theirs = run_ompl(q, budget)
            if theirs["ok"]:
                theirs["first_s"] = ompl_first_solution_s(q, budget)
            for name, row in (("ours", ours), ("ompl", theirs)):
                row["optimum"] = q["optimum"]
                results.setdefault((name, q["kind"], budget), []).append(row)
            gc.collect()
    print(f"{len(queries)} queries ({args.free} free space, {args.scenes} with seabed hill and "
          f"obstacle); R = {RADIUS} m, {VSPEED} m/s up/down at {SPEED} m/s")
    print()
    header = (f"{'planner':<24}{'set':<7}{'budget s':>9}{'success':>9}{'length/opt':>12}"
              f"{'first ms':>10}{'violations':>12}")
    print(header)
    print("-" * len(header))
    for budget in args.budgets:
        for kind in ("free", "scene"):
            ours = results.get(("ours", kind, budget), [])
            ompl = results.get(("ompl", kind, budget), [])
            if not ours:
                continue
            for label, rows, key, bad_key in (
                ("ours: RRT*", ours, "rrt_length", "rrt_violations"),
                ("ours: RRT* + smoothing", ours, "length", "violations"),
                ("OMPL RRTstar (Owen)", ompl, "length", "violations"),
            ):
                success, ratio, first, bad = summarise(rows, key, bad_key)
                print(f"{label:<24}{kind:<7}{budget:>9.2f}{success:>9}{ratio:>12}{first:>10}"
                      f"{bad:>12}")
    print()
    stages = [r.get("stage") for rows in results.values() for r in rows if r.get("stage")]
    notes = sorted({r["note"][:70] for k, rows in results.items() if k[0] == "ours"
                    for r in rows if r.get("note")})
    print(f"ours: {stages.count('smoothed')}/{len(stages)} answers smoothed; notes: "
          f"{'; '.join(notes) or 'none'}")
    kinds = sorted({v for k, rows in results.items() for r in rows for v in r.get(
        "violations", []) + r.get("rrt_violations", [])})
    if kinds:
        print("violations seen: " + "; ".join(kinds))
    failures = sorted({f"{k[0]} {k[1]} {k[2]}: {r.get('reason')}" for k, rows in results.items()
                       for r in rows if not r["ok"]})
    if failures:
        print("failures: " + "; ".join(failures))
    if smoothing_times:
        print(f"smoothing (build + IPOPT + checks), s: cold {smoothing_times[0]:.3f}, warm "
              f"median {statistics.median(smoothing_times[1:] or smoothing_times):.3f}, max "
              f"{max(smoothing_times):.3f}")
    print(owen_agreement(queries))
    sys.stdout.flush()
    # nanobind reports OMPL objects still alive at interpreter exit; nothing is left to free.
    os._exit(0)


if __name__ == "__main__":
    main()
