"""Detection quality over seeded random worlds nobody picked, through the simulator and the
detector, with no bus.

    .venv/bin/python bench/detection_quality.py [--worlds 30] [--first-seed 5000]
                                                [--empty 30] [--workers 2]

Each world (sim_frontseat/random_worlds.py: slopes, hills, roughness, noise, swath, lane
heading, skipped lanes, sonar-off windows, 0-3 targets anywhere, in skipped lanes too) is
surveyed by the simulated vehicle (turns, sonar-off windows and all), its soundings streamed to
a `Detection` ping batch by ping batch as the detector service does; then the fill lanes the
mission handler would plan for every gap are flown straight and detected again. `--empty`
more worlds with no target and a rough seabed (0.08-0.12 m) count false detections only.

Prints recall by target height and footprint, with targets that lay in the survey's gaps
(the survey sounded less of their top than the fill did) apart; false detections per km2 of
survey; centre and top-depth errors; and detection times
(the whole survey at once, the last streamed batch, and the update after the fill).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from schemas.frontseat import Mode  # noqa: E402
from schemas.mission import MissionSpec  # noqa: E402
from schemas.scenario import BoxTarget, Scenario  # noqa: E402
from services.detector.detection import Detection  # noqa: E402
from services.detector.planes import cell_ids  # noqa: E402
from services.mission_handler.subareas import fill_lanes  # noqa: E402
from sim_frontseat.passes import pings_along_lines  # noqa: E402
from sim_frontseat.payload.multibeam import MultibeamSonar  # noqa: E402
from sim_frontseat.random_worlds import random_world  # noqa: E402
from sim_frontseat.simulation import Simulation  # noqa: E402

CENTRE_TOL_M = 2.0
TOP_TOL_M = 0.5
BATCH_PINGS = 20  # what the service sends its worker at a time, about
SPECS_FROM = ("vehicle", "survey", "multibeam", "inspection")


@dataclass
class Truth:
    height_m: float
    footprint_m2: float
    in_gap: bool
    covered: bool
    found: bool = False
    centre_err_m: float | None = None
    top_err_m: float | None = None


@dataclass
class Outcome:
    seed: int
    area_km2: float
    truths: list[Truth] = field(default_factory=list)
    false: int = 0
    false_what: list[str] = field(default_factory=list)
    survey_s: float = 0.0  # the whole survey in one update
    last_batch_s: float = 0.0  # the last streamed batch's update (the report at the survey end)
    fill_s: float = 0.0  # the update after the fill


def _spec(w: Scenario) -> MissionSpec:
    return MissionSpec.model_validate({k: getattr(w, k).model_dump() for k in SPECS_FROM})


def _detection(w: Scenario) -> Detection:
    ins = w.inspection
    return Detection(w.survey.area, ins.gap_cell, ins.min_target_height, ins.min_soundings,
                     ping_spacing=w.vehicle.speed / w.multibeam.rate, seed=w.seed)


def fly(world: Scenario) -> Outcome:
    area = np.asarray(world.survey.area)
    out = Outcome(world.seed, float(np.ptp(area[:, 0]) * np.ptp(area[:, 1])) / 1e6)
    sim = Simulation(world)
    pings: list[np.ndarray] = []
    while sim.mode is not Mode.HANDOVER and sim.t < world.frontseat.mission_timeout:
        step = sim.step()
        if step.ping is not None:
            pings.append(step.ping.soundings)
    live = _detection(world)
    for k in range(0, len(pings), BATCH_PINGS):
        live.add(np.concatenate(pings[k:k + BATCH_PINGS]))
        t0 = time.perf_counter()
        survey = live.update()
        out.last_batch_s = time.perf_counter() - t0
    batch = _detection(world)
    batch.add(np.concatenate(pings))
    t0 = time.perf_counter()
    batch.update()
    out.survey_s = time.perf_counter() - t0

    spec = _spec(world)
    lines = []
    for gap in survey.gaps:
        lines += list(fill_lanes(gap, spec, survey.bathymetry).lines)
    sonar = MultibeamSonar(world.multibeam, sim.world, world.seed + 1)
    fill = pings_along_lines(sonar, lines, world.vehicle.speed / world.multibeam.rate)
    if fill:
        live.add(np.concatenate(fill))
    t0 = time.perf_counter()
    final = live.update()
    out.fill_s = time.perf_counter() - t0

    survey_pts = np.concatenate(pings)
    fill_pts = np.concatenate(fill) if fill else np.zeros((0, 3))
    counts = live.store.counts
    grid = live.grid
    used = set()
    for t in world.targets:
        box = isinstance(t, BoxTarget)
        height = t.size[2] if box else t.height
        footprint = t.size[0] * t.size[1] if box else math.pi * t.radius**2
        cell = int(cell_ids(grid, np.array([t.center]))[0])
        # In a gap: the survey sounded less of its top than the fill did.
        reach = 0.5 * min(t.size[0], t.size[1]) if box else t.radius
        seen = [int((np.hypot(p[:, 0] - t.center[0], p[:, 1] - t.center[1]) < reach).sum())
                for p in (survey_pts, fill_pts)]
        truth = Truth(height, footprint, seen[0] < 0.5 * seen[1],
                      covered=bool(counts[cell] > 0))
        top = float(sim.world.seabed_depth(*t.center)) - height
        near = [(math.dist(d.center_m, t.center), k) for k, d in enumerate(final.targets)]
        if near:
            dist, k = min(near)
            if dist <= CENTRE_TOL_M + 0.5 * math.sqrt(footprint):
                used.add(k)
                truth.centre_err_m = dist
                truth.top_err_m = abs(final.targets[k].top_depth_m - top)
                truth.found = dist <= CENTRE_TOL_M and truth.top_err_m <= TOP_TOL_M
        out.truths.append(truth)
    for k, d in enumerate(final.targets):
        if k not in used:
            out.false += 1
            out.false_what.append(f"[{d.center_m[0]:.0f}, {d.center_m[1]:.0f}] "
                                  f"{d.size_m[0]:.1f}x{d.size_m[1]:.1f}x{d.size_m[2]:.2f} m")
    return out


def _world(args: tuple[int, bool]) -> Outcome:
    seed, empty = args
    w = (random_world(seed, targets=0, min_roughness_m=0.08) if empty else random_world(seed))
    return fly(w)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=30)
    ap.add_argument("--first-seed", type=int, default=5000)
    ap.add_argument("--empty", type=int, default=30, help="target-free rough worlds as well")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    jobs = [(args.first_seed + k, False) for k in range(args.worlds)]
    jobs += [(args.first_seed + 10_000 + k, True) for k in range(args.empty)]
    started = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        outcomes = list(pool.map(_world, jobs))
    print(f"{len(jobs)} worlds ({args.worlds} with 0-3 targets, {args.empty} target-free and "
          f"rough) flown and detected in {time.perf_counter() - started:.0f} s\n")

    truths = [t for o in outcomes for t in o.truths]
    covered = [t for t in truths if t.covered]
    print(f"targets: {len(truths)}, in the covered area {len(covered)} "
          f"(in a survey gap {sum(t.in_gap for t in covered)})")
    print(f"  {'group':<28}{'found':>8}{'of':>5}{'recall':>9}")

    def row(name: str, group: list[Truth]) -> None:
        if group:
            n = sum(t.found for t in group)
            print(f"  {name:<28}{n:>8}{len(group):>5}{n / len(group):>9.1%}")

    for where, pick in (("in plain view", False), ("in a survey gap", True)):
        group = [t for t in covered if t.in_gap == pick]
        row(f"{where}, all", group)
        for lo, hi, name in ((1, 2, "1-2"), (2, 3, "2-3"), (3, 99, "3-5")):
            row(f"  {name} m tall", [t for t in group if lo <= t.height_m < hi])
        for lo, hi in ((0, 20), (20, 60), (60, 1e9)):
            label = f"  footprint {lo}-{hi:g} m2" if hi < 1e9 else f"  footprint > {lo} m2"
            row(label, [t for t in group if lo <= t.footprint_m2 < hi])
    missed = [t for t in covered if not t.found]
    for t in missed:
        print(f"  missed: {t.height_m:.1f} m tall, {t.footprint_m2:.0f} m2, in gap {t.in_gap}, "
              f"centre error {t.centre_err_m}, top error {t.top_err_m}")
    km2 = sum(o.area_km2 for o in outcomes)
    false = sum(o.false for o in outcomes)
    print(f"\nfalse detections: {false} over {km2:.2f} km2 of survey "
          f"({false / km2:.2f} per km2)")
    for o in outcomes:
        for what in o.false_what:
            print(f"  world {o.seed}: {what}")
    found = [t for t in covered if t.centre_err_m is not None]
    if found:
        ce = [t.centre_err_m for t in found]
        te = [t.top_err_m for t in found]
        print(f"centre error: median {statistics.median(ce):.2f} m, max {max(ce):.2f} m "
              f"(goal <= {CENTRE_TOL_M} m)")
        print(f"top-depth error: median {statistics.median(te):.2f} m, max {max(te):.2f} m "
              f"(goal <= {TOP_TOL_M} m)")

    def times(name: str, xs: list[float]) -> None:
        ms = sorted(1e3 * x for x in xs)
        print(f"  {name:<38} median {statistics.median(ms):7.1f} ms, max {ms[-1]:7.1f} ms")

    print("detection time (one process, this machine):")
    times("whole survey in one update", [o.survey_s for o in outcomes])
    times("last streamed batch (survey's end)", [o.last_batch_s for o in outcomes])
    times("update after the fill", [o.fill_s for o in outcomes])


if __name__ == "__main__":
    main()
