"""Seeded random worlds: scenarios nobody here picked, for claims that must hold beyond our own
files (tests, benchmarks, soaks). The same seed gives the same world; every world is a valid
scenario whose lanes overlap, so only the skipped lanes and sonar-off windows leave gaps.
"""

from __future__ import annotations

import math

import numpy as np

from schemas.scenario import Scenario
from sim_frontseat.protocol.survey import lane_pieces

SURVEY_DEPTH_M = 8.0
TARGET_SPACING_M = 40.0  # between target centres: one inspection pass each
EDGE_M = 15.0  # target centres are this far inside the area


def random_world(seed: int, *, targets: int | None = None, min_roughness_m: float = 0.03,
                 max_hill_m: float = 8.0) -> Scenario:
    """A survey box of 120-260 m by 160-300 m at any lane heading, on a seabed sloping up to
    2 % with 0-3 hills 2-8 m high (sigma 30-70 m) and a roughness of 0.03-0.12 m; multibeam
    range noise 0.02-0.1 m over a swath of 90-130 degrees; a skipped lane, a sonar-off window,
    or both; and 0-3 targets (`targets` fixes the count), boxes and cylinders at least 1 m
    tall of random size and yaw, anywhere in the area, one of them in the skipped lane half
    of the time. Lanes are 70-90 % of the narrowest swath apart, so the flown ones overlap.
    """
    rng = np.random.default_rng(seed)
    north, east = float(rng.uniform(120, 260)), float(rng.uniform(160, 300))
    depth = float(rng.uniform(30, 50))
    slope = [float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.02, 0.02))]
    hills = [{"center": [float(rng.uniform(0, north)), float(rng.uniform(0, east))],
              "height": float(rng.uniform(2, max_hill_m)), "sigma": float(rng.uniform(30, 70))}
             for _ in range(int(rng.integers(0, 4)))]
    seabed = {"depth": depth, "slope": slope, "hills": hills,
              "roughness": float(rng.uniform(min_roughness_m, max(min_roughness_m, 0.12)))}
    swath = float(rng.uniform(90, 130))
    heading = float(rng.uniform(0, 180))
    area = [[0.0, 0.0], [0.0, east], [north, east], [north, 0.0]]
    # The narrowest swath on the seabed: at the shallowest corner or hill top.
    shallowest = min(depth + slope[0] * n + slope[1] * e for n, e in area)
    shallowest -= sum(h["height"] for h in hills)
    altitude = max(shallowest - SURVEY_DEPTH_M, 10.0)
    spacing = float(rng.uniform(0.7, 0.9)) * 2 * altitude * math.tan(math.radians(swath / 2))
    lanes = len(lane_pieces([tuple(p) for p in area], spacing, math.radians(heading)))
    survey: dict = {"area": area, "depth": SURVEY_DEPTH_M, "lane_spacing": spacing,
                    "lane_heading": heading}
    gap = rng.random()
    skip = int(rng.integers(1, lanes - 1)) if lanes > 2 and gap < 0.7 else None
    if skip is not None:
        survey["skip_lanes"] = [skip]
    if skip is None or gap > 0.5:
        t0 = float(rng.uniform(150, 400))
        survey["sonar_off"] = [[t0, t0 + float(rng.uniform(15, 40))]]

    along = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading))])
    across = np.array([-along[1], along[0]])
    corners = np.asarray(area)
    c_lo, c_hi = (corners @ across).min(), (corners @ across).max()
    width = c_hi - c_lo
    count = max(1, math.ceil(width / spacing - 1e-9))
    first = c_lo + (width - (count - 1) * spacing) / 2

    placed: list[dict] = []
    wanted = int(rng.integers(0, 4)) if targets is None else targets
    in_gap = skip is not None and rng.random() < 0.5
    for _ in range(200 * max(wanted, 1)):
        if len(placed) >= wanted:
            break
        c = np.array([rng.uniform(EDGE_M, north - EDGE_M), rng.uniform(EDGE_M, east - EDGE_M)])
        if in_gap and not placed:  # on the skipped lane's line, within a few metres
            offset = first + skip * spacing + rng.uniform(-5, 5)
            c = c + (offset - c @ across) * across
            if not (EDGE_M <= c[0] <= north - EDGE_M and EDGE_M <= c[1] <= east - EDGE_M):
                continue
        if any(math.dist(c, t["center"]) < TARGET_SPACING_M for t in placed):
            continue
        centre = [float(c[0]), float(c[1])]
        if rng.random() < 0.6:
            length = float(rng.uniform(3, 20))
            placed.append({"kind": "box", "center": centre, "yaw": float(rng.uniform(0, 180)),
                           "size": [length, float(rng.uniform(2, min(8, length))),
                                    float(rng.uniform(1, 5))]})
        else:
            placed.append({"kind": "cylinder", "center": centre,
                           "radius": float(rng.uniform(1.25, 4)),
                           "height": float(rng.uniform(1, 4))})
    return Scenario.model_validate({
        "name": f"world-{seed}", "seed": seed,
        "start": [-40.0, float(rng.uniform(0, east))],
        "seabed": seabed, "targets": placed, "survey": survey,
        "multibeam": {"swath": swath, "noise": float(rng.uniform(0.02, 0.1))},
        "frontseat": {"mission_timeout": 5400.0},
        "inspection": {"target_clearance": float(rng.uniform(10, 12))},
    })
