"""How long scoring in truth takes (scoring/, issue 25) on synthetic one-hour missions over
random worlds: the survey's lanes flown again and again until an hour of 1 Hz rows, with a
drifting navigation and a reported target per true one. Campaigns score every mission, so
this must stay well under 10 s a mission.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from scoring import score  # noqa: E402
from sim_frontseat.random_worlds import random_world  # noqa: E402
from tests.helpers.reports import lawnmower, report, rows_along  # noqa: E402

HOUR_MISSION_S = 3600.0


def _hour(world, waypoints):
    """An hour of 1 Hz rows along the waypoints, flown again and again while they last less."""
    rows = rows_along(waypoints, world.vehicle.speed)
    while rows[-1, 0] < HOUR_MISSION_S:
        more = rows_along(waypoints[::-1] if len(rows) % 2 else waypoints, world.vehicle.speed,
                          t0_s=rows[-1, 0] + 1.0)
        rows = np.vstack([rows, more])
    return rows[rows[:, 0] <= HOUR_MISSION_S]


def hour_report(seed: int, new_ground: bool = False):
    """A random world's survey, then its lanes again until the hour is up (the fills and
    passes of a mission fly over surveyed ground); `new_ground`: the area grown until its
    survey alone takes the hour (the worst case: every ping on fresh ground)."""
    world = random_world(seed, targets=3, ocean=True)
    if new_ground:
        while rows_along(lawnmower(world), world.vehicle.speed)[-1, 0] < HOUR_MISSION_S:
            area = [(n * 1.2, e * 1.2) for n, e in world.survey.area]
            world = world.model_validate({**world.model_dump(), "survey": {
                **world.survey.model_dump(), "area": area}})
    rows = _hour(world, lawnmower(world))
    targets = [{"id": k, "center": t.center, "found_t": 100.0 * k}
               for k, t in enumerate(world.targets)]
    drift = lambda r: np.column_stack([0.002 * r[:, 0], -0.001 * r[:, 0]])  # noqa: E731
    return world, report(world, rows, nav_error=drift, targets=targets)


def main() -> None:
    for new_ground in (False, True):
        took, cpu = [], []
        print("survey, then its lanes again" if not new_ground else "an hour of survey alone")
        for seed in range(5):
            world, rep = hour_report(seed, new_ground)
            t0, c0 = time.perf_counter(), time.process_time()
            s = score(rep, world)
            took.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            print(f"  world {seed}: {len(rep.trajectory)} rows, {s.coverage.pings} pings "
                  f"({s.coverage.pings_cast} cast, {s.coverage.beams_cast} beams each): "
                  f"{took[-1]:.2f} s ({cpu[-1]:.2f} s CPU), coverage "
                  f"{s.coverage.truth_pct:.1f} %")
        print(f"  scoring a one-hour mission: median {statistics.median(took):.2f} s "
              f"({statistics.median(cpu):.2f} s CPU), max {max(took):.2f} s")


if __name__ == "__main__":
    main()
