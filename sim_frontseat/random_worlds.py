"""Seeded random worlds: scenarios nobody here picked, for claims that must hold beyond our own
files (tests, benchmarks, soaks). The same seed gives the same world; every world is a valid
scenario whose lanes overlap, so only the skipped lanes and sonar-off windows leave gaps.
With `ocean`, the water, the navigation and the sonar are those of the real ocean (design 4.2).
"""

from __future__ import annotations

import math

import numpy as np

from schemas.scenario import Scenario
from sim_frontseat.protocol.survey import lane_pieces, survey_legs

SURVEY_DEPTH_M = 8.0
TARGET_SPACING_M = 40.0  # between target centres: one inspection pass each
EDGE_M = 15.0  # target centres are this far inside the area
TIDE_SHARE = 0.4  # of the worlds with a current, this many also have a tide
TIDE_PERIOD_MISSION_S = 44712.0  # the lunar M2 tide, 12.42 h
MAX_RANDOM_WALK = 0.05  # m/sqrt(s): see real_ocean


# The real ocean the held-out soak and a campaign's random worlds fly: currents up to
# 0.4 m/s, navigation drift 0.1-0.5 % of the distance run, up to 0.5 % spikes and sound-speed
# errors up to 5 m/s (issue 25's claim holds over these).
CAMPAIGN_OCEAN = {"ocean": True, "max_current_mps": 0.4, "drift_pct": (0.1, 0.5),
                  "max_outliers": 0.005, "max_sound_speed_error_mps": 5.0}


def ocean_world(seed: int) -> Scenario:
    """A random world in the campaign's real ocean (CAMPAIGN_OCEAN)."""
    return random_world(seed, **CAMPAIGN_OCEAN)


def random_world(seed: int, *, targets: int | None = None, min_roughness_m: float = 0.03,
                 max_hill_m: float = 8.0, ocean: bool = False, max_current_mps: float = 0.5,
                 drift_pct: tuple[float, float] = (0.1, 0.6), max_outliers: float = 0.006,
                 max_sound_speed_error_mps: float = 6.0) -> Scenario:
    """A survey box of 120-260 m by 160-300 m at any lane heading, on a seabed sloping up to
    2 % with 0-3 hills 2-8 m high (sigma 30-70 m) and a roughness of 0.03-0.12 m; multibeam
    range noise 0.02-0.1 m over a swath of 90-130 degrees; a skipped lane, a sonar-off window,
    or both; and 0-3 targets (`targets` fixes the count), boxes and cylinders at least 1 m
    tall of random size and yaw, anywhere in the area, one of them in the skipped lane half
    of the time. Lanes are 70-90 % of the narrowest swath apart, so the flown ones overlap.

    `ocean` (off: the perfect ocean, and a seed gives the same world as before it existed)
    adds the real ocean to the same world, drawn from a stream of its own: `real_ocean`.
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
    world = Scenario.model_validate({
        "name": f"world-{seed}", "seed": seed,
        "start": [-40.0, float(rng.uniform(0, east))],
        "seabed": seabed, "targets": placed, "survey": survey,
        "multibeam": {"swath": swath, "noise": float(rng.uniform(0.02, 0.1))},
        "frontseat": {"mission_timeout": 5400.0},
        "inspection": {"target_clearance": float(rng.uniform(10, 12))},
    })
    if not ocean:
        return world
    return real_ocean(world, np.random.default_rng([seed, 3]), max_current_mps=max_current_mps,
                      drift_pct=drift_pct, max_outliers=max_outliers,
                      max_sound_speed_error_mps=max_sound_speed_error_mps)


def real_ocean(world: Scenario, rng: np.random.Generator, *, max_current_mps: float = 0.5,
               drift_pct: tuple[float, float] = (0.1, 0.6), max_outliers: float = 0.006,
               max_sound_speed_error_mps: float = 6.0) -> Scenario:
    """`world` in a real ocean: a current of 0-max_current_mps at any heading, with a tide in
    some worlds (the two together never above max_current_mps); a navigation that drifts by
    drift_pct of the distance travelled over the mission; outliers of 0-max_outliers and a
    sound-speed error of either sign up to max_sound_speed_error_mps.

    The drift has two parts. A velocity scale error s and a heading bias b put the estimate
    off by k = hypot(s, sin b) of the distance travelled, always in the same sense: a
    consistent distortion of the whole map, which the backseat cannot see and which moves no
    revisit. The random walk gives the rest, by its RMS over the mission (sqrt(2 T) times its
    density, T the survey's length at speed: most of a mission), up to MAX_RANDOM_WALK, and
    only it moves a target seen again. Each world splits the drift between the two at random.
    """
    strongest = float(rng.uniform(0.0, max_current_mps))
    heading = float(rng.uniform(0.0, 2.0 * math.pi))
    tide = None
    if rng.random() < TIDE_SHARE:
        amplitude = float(rng.uniform(0.0, strongest))  # the tide's share of the strongest
        tide = {"amplitude": amplitude, "period": TIDE_PERIOD_MISSION_S,
                "heading": float(rng.uniform(0.0, 360.0))}
        strongest -= amplitude
    current = [strongest * math.cos(heading), strongest * math.sin(heading)]

    drift = float(rng.uniform(*drift_pct)) / 100.0
    split = float(rng.uniform(0.0, 2.0 * math.pi))  # between scale error and heading bias
    speed = world.vehicle.speed
    mission_s = sum(leg.length_m for leg in survey_legs(world)) / speed
    # The random walk's share, capped: a DVL-aided INS wanders little over minutes (about half
    # a metre over the two minutes from a sighting to its pass at the cap), however far it
    # drifts over an hour; the consistent part carries the rest.
    per_drift = speed * mission_s / math.sqrt(2.0 * mission_s)  # m/sqrt(s) per unit of drift
    walk = min(drift * float(rng.uniform(0.0, 1.0)) * per_drift, MAX_RANDOM_WALK)
    consistent = drift - walk / per_drift
    navigation = {"velocity_scale_error": consistent * math.cos(split),
                  "heading_bias": math.degrees(math.asin(consistent * math.sin(split))),
                  "random_walk": walk}
    multibeam = {**world.multibeam.model_dump(), "outliers": float(rng.uniform(0, max_outliers)),
                 "sound_speed_error": float(rng.uniform(-1.0, 1.0)) * max_sound_speed_error_mps}
    ocean = {"current": current} if tide is None else {"current": current, "tide": tide}
    return Scenario.model_validate({**world.model_dump(), "ocean": ocean,
                                    "navigation": navigation, "multibeam": multibeam})
