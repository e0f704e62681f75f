"""Scenario and launch files: the documented fields load; every bad file names its field."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from schemas.files import FileError, load_yaml
from schemas.launch import LaunchFile
from schemas.scenario import BoxTarget, CylinderTarget, Scenario

REPO = Path(__file__).resolve().parents[3]
PAPER = REPO / "scenarios" / "paper-wreck.yaml"


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def refusal(tmp_path: Path, text: str) -> str:
    with pytest.raises(FileError) as err:
        load_yaml(Scenario, write(tmp_path, text))
    msg = str(err.value)
    assert "\n" not in msg
    return msg


def test_the_paper_scenario_loads_with_every_documented_field():
    s = load_yaml(Scenario, PAPER)
    assert s.name == "paper-wreck" and s.seed == 7 and s.start == (-30.0, 0.0)
    assert s.vehicle.speed == 1.5 and s.vehicle.max_vertical_speed == 0.3
    assert s.seabed.hills[0].center == (150.0, 250.0)
    assert isinstance(s.targets[0], BoxTarget) and s.targets[0].yaw == 30.0
    assert isinstance(s.targets[1], CylinderTarget) and s.targets[1].radius == 1.0
    assert s.survey.skip_lanes == [3] and s.survey.sonar_off == [(600.0, 660.0)]
    assert s.multibeam.beams == 256 and s.frontseat.handover_deadline == 10.0
    assert s.inspection.target_clearance == 15.0


def test_missing_fields_take_their_defaults(tmp_path):
    s = load_yaml(Scenario, write(tmp_path, "name: tiny\nvehicle: {speed: 2.0}\n"))
    assert s.name == "tiny" and s.vehicle.speed == 2.0
    assert s.vehicle.min_turn_radius == 15.0
    assert s.survey.depth == 10.0 and s.targets == []
    assert load_yaml(Scenario, write(tmp_path, "")).frontseat.mission_timeout == 7200.0


@pytest.mark.parametrize(
    ("text", "field", "problem"),
    [
        ("vehicle: {sped: 1.0}\n", "vehicle.sped", "unknown field"),
        ("colour: red\n", "colour", "unknown field"),
        ("vehicle: {speed: fast}\n", "vehicle.speed", "number"),
        ("vehicle: {speed: -1.5}\n", "vehicle.speed", "greater than 0"),
        ("vehicle: {min_turn_radius: 0}\n", "vehicle.min_turn_radius", "greater than 0"),
        ("survey: {area: [[0, 0], [0, 10]]}\n", "survey", "at least 3"),
        ("survey: {area: [[0, 0], [10, 10], [0, 10], [10, 0]]}\n", "survey", "crosses itself"),
        ("survey: {area: [[0, 0], [10, 10], [0, 10], [10, 0]]}\n", "survey",
         "edges 0 and 2 meet at [5, 5]"),
        ("survey: {area: [[0, 0], [0, 300], [100, 150], [200, 300], [200, 0], [100, 150]]}\n",
         "survey", "crosses itself (edges 1 and 4 meet at [100, 150])"),
        ("survey: {area: [[0, 0], [0, 5], [0, 10], [0, 15]]}\n", "survey", "in a line"),
        ("survey: {area: [[0, 0], [0, 300], [0, 300], [200, 300], [200, 0]]}\n", "survey",
         "repeats corner 1 [0, 300] as corner 2"),
        ("survey: {area: [[0, 0], [0, 300], [200, 300], [200, 0], [0, 0]]}\n", "survey",
         "repeats its first corner [0, 0] at the end"),
        ("survey: {depth: 50}\n", "survey.depth", "at or below the seabed"),
        ("seabed: {hills: [{center: [100, 100], height: 40, sigma: 20}]}\n", "survey.depth",
         "at or below the seabed"),
        # A hill too narrow for the sampling grid, its top on the area's north edge.
        ("seabed: {hills: [{center: [300, 201], height: 40, sigma: 0.5}]}\n", "survey.depth",
         "at or below the seabed, which is 5.0 m deep at [300, 201]"),
        ("targets: [{kind: sphere, center: [0, 0]}]\n", "targets[0]", "kind"),
        ("targets: [{kind: box, center: [0, 0], size: [1, 1]}]\n", "targets[0].box.size", ""),
        ("survey: {sonar_off: [[50, 10]]}\n", "sonar_off[0]", "before it starts"),
        ("multibeam: {swath: 200}\n", "multibeam.swath", "less than 180"),
        ("vehicle: {max_vertical_speed: 2.0}\n", "vehicle", "below speed"),
    ],
)
def test_bad_scenarios_name_the_field(tmp_path, text, field, problem):
    msg = refusal(tmp_path, text)
    assert field in msg, msg
    assert problem in msg, msg


def test_not_yaml_and_not_a_mapping(tmp_path):
    assert "not valid YAML at line 2" in refusal(tmp_path, "name: a\n  vehicle: [\n")
    assert "expected a mapping" in refusal(tmp_path, "- 1\n- 2\n")
    with pytest.raises(FileError, match="cannot read"):
        load_yaml(Scenario, tmp_path / "missing.yaml")


@given(depth=st.floats(1, 90), seabed=st.floats(5, 120))
def test_survey_depth_is_refused_exactly_when_it_reaches_the_seabed(tmp_path_factory, depth,
                                                                    seabed):
    p = tmp_path_factory.mktemp("s") / "s.yaml"
    p.write_text(yaml.safe_dump({"survey": {"depth": depth}, "seabed": {"depth": seabed}}))
    if depth >= seabed:
        with pytest.raises(FileError, match=r"survey\.depth"):
            load_yaml(Scenario, p)
    else:
        assert load_yaml(Scenario, p).survey.depth == depth


def test_launch_file_checks(tmp_path):
    p = tmp_path / "l.yaml"
    p.write_text("services:\n  - {name: a, service: echo}\n  - {name: a, service: echo}\n")
    with pytest.raises(FileError, match=r"duplicate name .a."):
        load_yaml(LaunchFile, p)
    p.write_text("router: null\nservices:\n  - {name: a, service: echo}\n")
    with pytest.raises(FileError, match="connect"):
        load_yaml(LaunchFile, p)
    p.write_text("services:\n  - {name: a, service: 'not a name'}\n")
    with pytest.raises(FileError, match=r"services\[0\]\.service"):
        load_yaml(LaunchFile, p)
    p.write_text("services:\n  - {name: a, service: 'pkg.mod:Cls', params: {x: 1}}\n")
    spec = load_yaml(LaunchFile, p)
    assert spec.router.listen == ["tcp/127.0.0.1:7447"] and spec.services[0].params == {"x": 1}
