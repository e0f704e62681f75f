"""Detection over the whole mission: updates as soundings arrive, stable ids, what the fill
finds, and the significance rule that keeps seabed texture out."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, example, given
from hypothesis import strategies as st

from schemas.scenario import Hill
from services.detector import detect
from services.detector.detection import Detection
from services.detector.significance import Evidence, judge
from services.detector.targets import TargetBox
from sim_frontseat.clouds import BoxTarget, CylinderTarget, survey
from sim_frontseat.random_worlds import random_world
from tests.helpers.budget import examples
from tests.helpers.surveys import lane_pings, small
from tests.unit.services.detector.test_detector import PLAN, SLOTS, seabed, target_at

# Whole surveys, updated as they arrive, of ~0.4-0.8 s an example: counted by
# tests/helpers/budget.py, which draws a quarter of them in `make test-fast`.
SURVEYS = (HealthCheck.too_slow,)


def key(t):
    """A target as Detection finds it (the bus's type), less its id."""
    return (t.center_m, t.size_m, t.yaw_rad, t.top_depth_m, t.points)


@examples(10, suppress=SURVEYS)
@given(objects=st.lists(st.sampled_from(range(4)), min_size=1, max_size=4, unique=True)
       .flatmap(lambda ks: st.tuples(*[target_at(SLOTS[k]) for k in ks])),
       cuts=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6),
       noise=st.floats(0.02, 0.1), seed=st.integers(0, 2**16))
def test_an_updated_detection_equals_one_over_the_same_soundings(objects, cuts, noise, seed):
    cloud = survey(replace(PLAN, noise_m=noise), seabed(26.0, (0.01, -0.005), []),
                   list(objects), spikes=1e-4, seed=seed)
    pts = cloud.soundings
    bounds = [0, *sorted(int(c * len(pts)) for c in cuts), len(pts)]
    live = Detection(cloud.area, seed=3)
    for a, b in itertools.pairwise(bounds):
        live.add(pts[a:b])
        last = live.update()
    batch = Detection(cloud.area, seed=3)
    batch.add(pts)
    once = batch.update()
    assert np.array_equal(last.bathymetry.planes, once.bathymetry.planes)
    assert sorted(map(key, last.targets)) == sorted(map(key, once.targets))
    assert last.gaps == once.gaps
    assert last.soundings == once.soundings
    # detect() is that one update, in the report's terms (degrees)
    public = detect(pts, cloud.area, seed=3)
    assert sorted((t.center, t.size, t.yaw, t.top_depth, t.points) for t in public.targets) == (
        sorted((t.center_m, t.size_m, float(np.degrees(t.yaw_rad)), t.top_depth_m, t.points)
               for t in once.targets))
    assert [(g.polygon, g.area) for g in public.gaps] == [(g.polygon_m, g.area_m2)
                                                          for g in once.gaps]


@examples(6, suppress=SURVEYS)
@given(objects=st.lists(st.sampled_from(range(4)), min_size=2, max_size=4, unique=True)
       .flatmap(lambda ks: st.tuples(*[target_at(SLOTS[k]) for k in ks])),
       chunks=st.integers(2, 8), report_at=st.floats(0.3, 1.0), seed=st.integers(0, 2**16))
def test_a_restart_from_the_soundings_and_the_ids_gives_the_same_targets_the_same_ids(
        objects, chunks, report_at, seed):
    """What a restarted detector does with its spool: every sounding up to the last report
    in one update of a new Detection told the ids as they stood; and then it goes on."""
    cloud = survey(PLAN, seabed(26.0, (0.0, 0.01), []), list(objects), seed=seed)
    parts = np.array_split(cloud.soundings, chunks)
    k = max(1, int(report_at * chunks))
    live = Detection(cloud.area, seed=5)
    for part in parts[:k]:
        live.add(part)
        reported = live.update()
    again = Detection(cloud.area, seed=5)
    again.restore_ids(live.ids())
    again.add(np.concatenate(parts[:k]))
    restored = again.update()
    assert restored.new_ids == []
    assert sorted((t.id, key(t)) for t in restored.targets) == sorted(
        (t.id, key(t)) for t in reported.targets)
    assert np.array_equal(restored.bathymetry.planes, reported.bathymetry.planes)
    # and both go on alike: the same soundings next give the same ids, new ones included
    for part in parts[k:]:
        live.add(part)
        again.add(part)
        a, b = live.update(), again.update()
        assert sorted((t.id, key(t)) for t in a.targets) == sorted(
            (t.id, key(t)) for t in b.targets)


@examples(8, suppress=SURVEYS)
@given(objects=st.lists(st.sampled_from(range(4)), min_size=2, max_size=4, unique=True)
       .flatmap(lambda ks: st.tuples(*[target_at(SLOTS[k]) for k in ks])),
       chunks=st.integers(3, 12), seed=st.integers(0, 2**16))
# Found by a fresh-clone run: the box is significant on its first partial view, not on the
# next (more seabed around it), then again; it must come back with the id it had.
@example(objects=(BoxTarget(kind="box", center=(30.480212024099508, 30.451183633421202),
                            size=(13.064857450151763, 8.410039148959886, 1.0),
                            yaw=155.10843640658462),
                  CylinderTarget(kind="cylinder", center=(89.36263514728117, 105.0),
                                 radius=1.6075555264982926, height=1.1132072904239947)),
         chunks=6, seed=5696)
# Found by a loaded run: a box's wall at one swath's edge and its top from the next lane,
# 3 m apart, are two targets until the lane goes on over the rest of it.
@example(objects=(
    BoxTarget(kind="box", center=(90.0, 106.32925418268698),
              size=(12.84028888927093, 7.546548349257842, 3.0), yaw=51.72601811903095),
    BoxTarget(kind="box", center=(30.0, 35.273697968741715),
              size=(14.0, 8.230390524756338, 2.958017386544704), yaw=128.57388060687597),
    BoxTarget(kind="box", center=(90.02771696682636, 37.45267285541134),
              size=(11.301792234344315, 8.5, 2.909661061960485), yaw=172.49734191038166),
    CylinderTarget(kind="cylinder", center=(30.0, 105.00006103515625),
                   radius=2.179802746211081, height=1.1)),
    chunks=6, seed=7873)
def test_a_target_seen_again_keeps_its_id_and_is_never_a_second_one(objects, chunks, seed):
    """Each object ends with one id, the one it was first given or, when it was first seen
    as pieces too far apart to link, the oldest of theirs (the others are retired into it,
    and never come back)."""
    cloud = survey(PLAN, seabed(26.0, (0.0, 0.01), []), list(objects), seed=seed)
    live = Detection(cloud.area)
    ids_of: dict[int, set[int]] = {k: set() for k in range(len(cloud.targets))}
    issued: set[int] = set()
    for part in np.array_split(cloud.soundings, chunks):
        live.add(part)
        result = live.update()
        issued |= set(result.new_ids)
        for t in result.targets:
            near = [math.dist(t.center_m, truth.center) for truth in cloud.targets]
            ids_of[int(np.argmin(near))].add(t.id)
        assert len({t.id for t in result.targets}) == len(result.targets)
        assert not {t.id for t in result.targets} & set(result.merged)
    final = {t.id for t in result.targets}
    assert len(final) == len(cloud.targets)
    for ids in ids_of.values():
        assert len({result.merged.get(k, k) for k in ids}) == 1, (ids_of, result.merged)
        assert min(ids) in final  # the oldest id stays
    assert issued == final | set(result.merged)  # no id given to a passing fragment
    assert set(result.merged.values()) <= final


def test_a_target_in_a_skipped_lane_is_found_when_the_lane_is_filled():
    box = BoxTarget(kind="box", center=(60.0, 70.0), size=(8.0, 4.0, 2.0), yaw=30.0)
    bed = seabed(26.0, (0.01, 0.0), [])
    lanes = replace(PLAN, skip_lanes=(2,))  # the lane at east 70 m, over the box
    live = Detection(PLAN_AREA)
    live.add(survey(lanes, bed, [box], seed=1).soundings)
    before = live.update()
    assert before.targets == []  # the neighbours' swath edges see it too sparsely
    fill = replace(PLAN, lanes_e=(70.0,))
    live.add(survey(fill, bed, [box], seed=2).soundings)
    after = live.update()
    assert len(after.targets) == 1 and after.new_ids == [after.targets[0].id]
    assert math.dist(after.targets[0].center_m, box.center) < 1.0


PLAN_AREA = [(0.0, 0.0), (0.0, 140.0), (120.0, 140.0), (120.0, 0.0)]


@examples(6, suppress=SURVEYS)
@given(seed=st.integers(0, 2**20), hill=st.tuples(st.floats(20, 80), st.floats(20, 100),
                                                  st.floats(4, 8), st.floats(30, 70)))
def test_no_target_appears_on_a_rough_hilly_seabed_without_any(seed, hill):
    world = small(random_world(seed, targets=0, min_roughness_m=0.08))
    n, e, height, sigma = hill
    bed = world.seabed.model_copy(update={"hills": [Hill(center=(n, e), height=height,
                                                         sigma=sigma)]})
    world = world.model_copy(update={"seabed": bed})
    result = detect(np.concatenate(lane_pings(world)), world.survey.area)
    assert result.targets == [], result.targets


def box(median_m: float, points: int = 200, size: float = 5.0) -> TargetBox:
    return TargetBox(center_ne_m=(0.0, 0.0), length_m=size, width_m=size,
                     height_m=median_m + 0.2, yaw_rad=0.0, top_depth_m=20.0, points=points,
                     median_height_m=median_m, upper_height_m=median_m + 0.1)


@given(noise=st.floats(0.001, 0.3), more=st.floats(1.01, 3.0), median=st.floats(0.1, 3.0))
def test_the_significance_threshold_rises_with_the_noise(noise, more, median):
    quiet = Evidence(box(median), noise, 8.0, 0.5)
    loud = Evidence(box(median), noise * more, 8.0, 0.5)
    assert loud.threshold_m >= quiet.threshold_m >= 0.5
    assert judge(loud) <= judge(quiet)  # what noise makes believable, more noise never does
    if noise * more > 0.5 / 8.0:
        assert loud.threshold_m > quiet.threshold_m


def test_a_cluster_as_sparse_as_chance_is_no_target():
    dense = Evidence(box(1.5, points=200), 0.05, 8.0, 0.5)
    sparse = Evidence(box(1.5, points=20), 0.05, 8.0, 0.5)
    assert judge(dense) and not judge(sparse)
    assert "soundings where a real object" in sparse.why_not()
