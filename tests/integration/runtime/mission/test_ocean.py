"""Whole missions in the real ocean, judged in truth: held-out random worlds with currents, a
drifting navigation and sonar artefacts, and the paper's mission in them with the relocation
turned off, to show what it is for. The soak suite runs them (make test-soak)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from schemas.files import load_yaml
from schemas.frontseat import Mode
from schemas.scenario import Scenario
from scoring import score
from services.mission_handler.params import HandlerParams
from services.planner.service import PlannerParams
from sim_frontseat.random_worlds import random_world
from tests.conftest import REPO
from tests.integration.runtime.mission.test_mission import assert_surfaced_near, run_auv

WORLDS = range(1000, 1020)  # held out: no code here was tuned on them
TALL_M = 1.0


@pytest.mark.soak
@pytest.mark.timeout(3000)
def test_twenty_ocean_worlds_find_and_inspect_every_target_in_truth(tmp_path: Path):
    """Currents up to 0.4 m/s, navigation drift 0.1-0.5 % of the distance travelled, up to
    0.5 % spikes and sound-speed errors up to 5 m/s: every target at least 1 m tall is found
    and inspected within 2 m in truth, with no false detection, coverage in truth of at least
    99 %, the limits kept, no LOITER, and no plan later than the search's budget plus the
    smoothing's limit."""
    ceiling_s = HandlerParams().plan_budget_s + PlannerParams().smooth_time_s
    scores, latest = {}, {}
    for seed in WORLDS:
        world = random_world(seed, ocean=True, max_current_mps=0.4, drift_pct=(0.1, 0.5),
                             max_outliers=0.005, max_sound_speed_error_mps=5.0)
        path = tmp_path / f"{world.name}.yaml"
        path.write_text(yaml.safe_dump(world.model_dump(mode="json")))
        res, report = run_auv(path, tmp_path / world.name, speed="max", timeout_s=900)
        sc = scores[seed] = score(report, world)
        latest[seed] = max((p.planning_s for p in report.plan), default=0.0)
        print(seed, report.result, sc.passed, sc.reasons, f"slowest plan {latest[seed]:.3f} s")
        assert (res.returncode == 0) == (report.result == "completed"), (seed, res.returncode)
        assert not [e for e in report.timeline if e.mode is Mode.LOITER], seed
        assert_surfaced_near(report, world)
    tall = [t for sc in scores.values() for t in sc.targets if t.height_m >= TALL_M]
    assert tall, "the worlds held no target"
    assert all(t.found for t in tall), [(s, t) for s, sc in scores.items() for t in sc.targets
                                        if not t.found]
    assert all(t.inspected for t in tall)
    assert all(not sc.false_detections for sc in scores.values())
    assert all(sc.coverage.truth_pct >= 99.0 for sc in scores.values())
    assert all(all(lim.kept for lim in sc.limits) for sc in scores.values())
    assert max(latest.values()) <= ceiling_s, latest


@pytest.mark.soak
@pytest.mark.timeout(600)
def test_without_finding_targets_again_the_drifting_mission_misses_one_in_truth(
        tmp_path: Path):
    """The capability matters: the same mission, every pass flown where the survey saw its
    target (`--set mission.relocate=false`), passes more than 2 m from one in truth."""
    scenario_file = REPO / "scenarios" / "currents-drift.yaml"
    scenario = load_yaml(Scenario, scenario_file)
    _, report = run_auv(scenario_file, tmp_path, speed="max",
                        sets=("mission.relocate=false",))
    assert report.drift is None and all(t.relocation is None for t in report.targets)
    sc = score(report, scenario)
    missed = [t for t in sc.targets if not t.inspected]
    assert missed, [(t.kind, t.pass_distance_m) for t in sc.targets]
    assert all(t.pass_distance_m is None or t.pass_distance_m > 2.0 for t in missed)
    assert any(math.isfinite(t.pass_distance_m or math.inf) for t in sc.targets)
