"""Seeded random worlds: scenarios nobody here picked, for claims that must hold beyond our
own files. The same seed gives the same world."""

from __future__ import annotations

import math

import numpy as np

from schemas.scenario import Scenario


def random_world(seed: int) -> Scenario:
    """A survey box of 120-240 m by 160-280 m on a sloping, hilly, rough seabed, with one to
    three targets (boxes or cylinders) and a coverage gap (a lane left out, or the sonar off
    for a while); a mission of 15 to 30 minutes."""
    rng = np.random.default_rng(seed)
    north, east = float(rng.uniform(120, 240)), float(rng.uniform(160, 280))
    depth = float(rng.uniform(28, 45))
    hills = [{"center": [float(rng.uniform(0, north)), float(rng.uniform(0, east))],
              "height": float(rng.uniform(2, 6)), "sigma": float(rng.uniform(30, 60))}
             for _ in range(int(rng.integers(0, 3)))]
    spacing = float(rng.uniform(60, 80))
    lanes = max(math.floor(east / spacing) + 1, 2)
    targets: list[dict] = []
    wanted = int(rng.integers(1, 4))
    while len(targets) < wanted:
        c = [float(rng.uniform(25, north - 25)), float(rng.uniform(25, east - 25))]
        if any(math.dist(c, t["center"]) < 45 for t in targets):
            continue
        if rng.random() < 0.6:
            targets.append({"kind": "box", "center": c, "yaw": float(rng.uniform(0, 180)),
                            "size": [float(rng.uniform(6, 14)), float(rng.uniform(3, 7)),
                                     float(rng.uniform(1.5, 3.0))]})
        else:
            targets.append({"kind": "cylinder", "center": c, "radius": float(rng.uniform(1.5, 4)),
                            "height": float(rng.uniform(1.5, 3.0))})
    survey: dict = {"area": [[0, 0], [0, east], [north, east], [north, 0]], "depth": 8.0,
                    "lane_spacing": spacing, "lane_heading": 0.0}
    if rng.random() < 0.5:
        survey["skip_lanes"] = [int(rng.integers(1, lanes - 1))] if lanes > 2 else []
    if not survey.get("skip_lanes"):
        t0 = float(rng.uniform(60, 200))
        survey["sonar_off"] = [[t0, t0 + float(rng.uniform(15, 40))]]
    return Scenario.model_validate({
        "name": f"world-{seed}", "seed": seed, "start": [-40.0, float(rng.uniform(0, east))],
        "seabed": {"depth": depth, "slope": [float(rng.uniform(-0.02, 0.02)),
                                             float(rng.uniform(-0.02, 0.02))],
                   "hills": hills, "roughness": float(rng.uniform(0.03, 0.1))},
        "targets": targets, "survey": survey,
        "frontseat": {"mission_timeout": 3600.0},
        "inspection": {"target_clearance": float(rng.uniform(10, 12))},
    })
