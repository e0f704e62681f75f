"""The flight record keeps the truth and the navigation apart, at the same times, and its
navigation file says which the trajectory is."""

from __future__ import annotations

import json
import math
from pathlib import Path

from schemas.frontseat import Mode
from schemas.report import NavigationRecord
from schemas.scenario import Scenario
from sim_frontseat.protocol.record import FlightRecord
from sim_frontseat.simulation import Simulation


def test_ours_records_the_truth_and_beside_it_the_estimate(tmp_path: Path):
    sc = Scenario.model_validate({
        "seabed": {"depth": 40.0, "roughness": 0.0},
        "survey": {"area": [[0, 0], [0, 40], [200, 40], [200, 0]], "depth": 10.0,
                   "lane_spacing": 60.0, "sonar_off": [[0.0, 1e6]]},
        "navigation": {"heading_bias": 2.0, "velocity_scale_error": 0.01},
        "ocean": {"current": [0.1, 0.2]}})
    sim, record = Simulation(sc), FlightRecord()
    truths = []
    while sim.mode in (Mode.DIVE, Mode.SURVEY) and sim.t < 200.0:
        step = sim.step()
        row = sim.steps % 10 == 0
        record.add(sim.truth_nav(), row=row, estimate=step.nav)
        if row:
            truths.append((step.truth.north_m, step.truth.east_m))
    paths = {k: tmp_path / f"{k}.json" for k in ("trajectory", "flown", "navigation")}
    record.write(*paths.values())
    trajectory = json.loads(paths["trajectory"].read_text())
    nav = NavigationRecord.model_validate_json(paths["navigation"].read_text())
    assert nav.trajectory_source == "truth"
    assert [r[0] for r in nav.rows] == [r[0] for r in trajectory]
    assert all(math.dist(r[1:3], t) < 0.01 for r, t in zip(trajectory, truths, strict=True))
    # 200 s at 2 degrees of bias: the estimate has strayed metres from the truth.
    assert math.dist(nav.rows[-1][1:], trajectory[-1][1:3]) > 3.0
    assert len(trajectory[0]) == 6  # the trajectory's rows as they always were


def test_a_frontseat_without_the_truth_records_its_estimate_as_both(tmp_path: Path):
    sim = Simulation(Scenario.model_validate({"survey": {"sonar_off": [[0.0, 1e6]]}}))
    record = FlightRecord(trajectory_source="estimate")
    for _ in range(30):
        record.add(sim.step().nav, row=True)
    record.write(None, None, tmp_path / "navigation.json")
    nav = NavigationRecord.model_validate_json((tmp_path / "navigation.json").read_text())
    assert nav.trajectory_source == "estimate"
    assert [list(r) for r in nav.rows] == [r[:3] for r in record.rows]
