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


def hour_report(seed: int):
    world = random_world(seed, targets=3, ocean=True)
    lanes = lawnmower(world)
    rows = rows_along(lanes, world.vehicle.speed)
    while rows[-1, 0] < HOUR_MISSION_S:  # fly the lanes again, from where the last run ended
        more = rows_along(lanes[::-1] if len(rows) % 2 else lanes, world.vehicle.speed,
                          t0_s=rows[-1, 0] + 1.0)
        rows = np.vstack([rows, more])
    rows = rows[rows[:, 0] <= HOUR_MISSION_S]
    targets = [{"id": k, "center": t.center, "found_t": 100.0 * k}
               for k, t in enumerate(world.targets)]
    drift = lambda r: np.column_stack([0.002 * r[:, 0], -0.001 * r[:, 0]])  # noqa: E731
    return world, report(world, rows, nav_error=drift, targets=targets)


def main() -> None:
    took = []
    for seed in range(5):
        world, rep = hour_report(seed)
        t0 = time.perf_counter()
        s = score(rep, world)
        took.append(time.perf_counter() - t0)
        print(f"world {seed}: {len(rep.trajectory)} rows, {s.coverage.pings} pings "
              f"({s.coverage.pings_cast} cast, {s.coverage.beams_cast} beams each): "
              f"{took[-1]:.2f} s, coverage {s.coverage.truth_pct:.1f} %")
    print(f"scoring a one-hour mission: median {statistics.median(took):.2f} s, "
          f"max {max(took):.2f} s")


if __name__ == "__main__":
    main()
