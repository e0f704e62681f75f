"""The whole score of a synthetic mission: a false detection, a limit broken or a LOITER
fail it, each with its reason."""

from __future__ import annotations

import functools

from schemas.frontseat import Mode
from scoring import score
from tests.helpers.reports import flat_world, lawnmower, report, rows_along

CYLINDER = {"kind": "cylinder", "center": [60.0, 80.0], "radius": 3.0, "height": 2.0}


@functools.cache
def _flown():
    """A survey, then a pass over the cylinder at its clearance depth (30 - 2 - 10 = 18 m),
    descending to it at 0.25 m/s."""
    world = flat_world(targets=[CYLINDER])
    survey = lawnmower(world)
    rows = rows_along([*survey, (-30.0, 80.0, 8.0), (30.0, 80.0, 18.0), (90.0, 80.0, 18.0)])
    return world, rows


def test_the_nominal_mission_passes():
    world, rows = _flown()
    s = score(report(world, rows, targets=[{"id": 1, "center": (60.5, 80.0), "found_t": 9}]),
              world)
    assert s.passed and s.reasons == [] and s.recall == 1.0 and s.inspected == 1


def test_a_target_nowhere_near_a_true_one_is_a_false_detection():
    world, rows = _flown()
    reported = [{"id": 1, "center": (60.5, 80.0), "found_t": 9},
                {"id": 2, "center": (20.0, 140.0), "found_t": 9}]
    s = score(report(world, rows, targets=reported), world)
    assert not s.passed and s.recall == 1.0
    assert [f.report_id for f in s.false_detections] == [2]
    assert any("false detection" in r for r in s.reasons)


def test_limits_broken_and_loiters_fail_it():
    world, rows = _flown()
    rep = report(world, rows, targets=[{"id": 1, "center": (60.5, 80.0), "found_t": 9}],
                 timeline=[(100.0, Mode.LOITER), (130.0, Mode.BACKSEAT)])
    deep = world.vehicle.max_depth + 0.5
    rep = rep.model_copy(update={"limits": rep.limits.model_copy(update={"max_depth": deep})})
    s = score(rep, world)
    assert not s.passed
    assert [lim.name for lim in s.limits if not lim.kept] == ["max_depth"]
    assert [e.t for e in s.loiters] == [100.0]
    assert any("LOITER" in r for r in s.reasons) and any("max_depth" in r for r in s.reasons)
    assert score(rep, world, loiter_ok=True).reasons == [
        r for r in s.reasons if "LOITER" not in r]
