"""Where the detector's robustness to the multibeam's artefacts stops: spikes along the beam
and a sound-speed error's smile (design 4.2), swept over seeded random worlds, with no bus.

    .venv/bin/python bench/artefacts.py [--worlds 24] [--first-seed 7000] [--workers 2]
                                        [--only-guarantee]

Each world (random_worlds, cropped to 90 x 110 m with its targets moved in and the middle
lane skipped when it skips one: tests/helpers/artefacts.py) is surveyed lane by lane, clean
and under each artefact, and detected. Prints a row per artefact: targets found where none
stands (false), targets at least 1 m tall found clean but not now (missed), gap cells the
spikes hid (gaps of the real returns alone that the artefacted survey calls covered), and gap
cells changed elsewhere than on a clean gap's edge (new or lost), with the detection time.
--only-guarantee sweeps only what the guarantee covers (0.5 % spikes, 5 m/s either way, both
together) and its first steps beyond (1 % spikes, 10 m/s).
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy import ndimage

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from schemas.scenario import BoxTarget  # noqa: E402
from sim_frontseat.payload.world import World  # noqa: E402
from sim_frontseat.random_worlds import random_world  # noqa: E402
from tests.helpers.artefacts import (  # noqa: E402
    Artefacts,
    cropped,
    detected,
    lane_survey,
    matched,
)

OUTLIERS = (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2)
SOUND_SPEED_ERRORS_MPS = (-40.0, -20.0, -10.0, -5.0, -2.0, 2.0, 5.0, 10.0, 20.0, 40.0)


ALL = ([(x, 0.0) for x in OUTLIERS] + [(0.0, e) for e in SOUND_SPEED_ERRORS_MPS]
       + [(0.005, 5.0), (0.005, -5.0)])
GUARANTEE = [(0.005, 0.0), (0.01, 0.0), (0.0, -10.0), (0.0, -5.0), (0.0, 5.0), (0.0, 10.0),
             (0.005, 5.0), (0.005, -5.0)]


def one_world(seed: int, artefacts: tuple[tuple[float, float], ...] = tuple(ALL),
              ) -> list[tuple[float, float, int, int, int, int, float]]:
    """(outliers, error, false, missed, hidden, changed off the edge, detect s) per artefact."""
    w = cropped(random_world(seed, targets=3))
    world = World(w)
    clean, gap0, _ = detected(w, lane_survey(w, Artefacts(), world).soundings)
    seen0, _ = matched(w, clean)
    tall = [h and (t.size[2] if isinstance(t, BoxTarget) else t.height) >= 1.0
            for t, h in zip(w.targets, seen0, strict=True)]
    four = ndimage.generate_binary_structure(2, 1)
    edge = ndimage.binary_dilation(gap0, four) & ndimage.binary_dilation(~gap0, four)
    rows = []
    for a in (Artefacts(x, e) for x, e in artefacts):
        s = lane_survey(w, a, world)
        found, gap, took = detected(w, s.soundings)
        _, real, _ = detected(w, s.seabed)
        seen, false = matched(w, found)
        missed = sum(t and not now for t, now in zip(tall, seen, strict=True))
        hidden = int((real & ~gap).sum())
        off_edge = int(((gap != gap0) & ~edge).sum())
        rows.append((a.outliers, a.sound_speed_error_mps, false, missed, hidden, off_edge, took))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=24)
    ap.add_argument("--first-seed", type=int, default=7000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only-guarantee", action="store_true")
    args = ap.parse_args()
    started = time.perf_counter()
    seeds = range(args.first_seed, args.first_seed + args.worlds)
    sweep = tuple(GUARANTEE if args.only_guarantee else ALL)
    with ProcessPoolExecutor(args.workers) as pool:
        per_world = list(pool.map(one_world, seeds, [sweep] * len(seeds)))
    print(f"{args.worlds} worlds, each clean and under {len(per_world[0])} artefacts, in "
          f"{time.perf_counter() - started:.0f} s\n")
    print(f"{'outliers':>9}{'c err m/s':>10}{'false':>7}{'missed':>8}{'hidden':>8}"
          f"{'gap off edge':>14}{'worlds hit':>12}{'detect ms':>11}  worlds")
    for k, row in enumerate(per_world[0]):
        rs = [w[k] for w in per_world]
        bad = sum(any(r[2:6]) for r in rs)
        print(f"{row[0]:>9.3f}{row[1]:>10.0f}{sum(r[2] for r in rs):>7}"
              f"{sum(r[3] for r in rs):>8}{sum(r[4] for r in rs):>8}{sum(r[5] for r in rs):>14}"
              f"{bad:>12}{1e3 * float(np.median([r[6] for r in rs])):>11.0f}"
              f"  {' '.join(str(s) for s, r in zip(seeds, rs, strict=True) if any(r[2:6]))}")


if __name__ == "__main__":
    main()
