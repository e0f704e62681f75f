"""What a campaign flies (campaign/missions.py): files and directories as given, seeded random
worlds, one name each; a file that does not validate is a mission that says why."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from campaign.missions import CampaignInputError, collect, safe_name
from sim_frontseat.random_worlds import ocean_world
from tests.conftest import REPO

SCENARIOS = REPO / "scenarios"


def test_a_directory_gives_each_of_its_scenarios_by_name_then_the_random_worlds():
    missions = collect([str(SCENARIOS)], random_n=3, seed=40)
    files = sorted(p for p in SCENARIOS.iterdir() if p.suffix == ".yaml")
    assert [m.source for m in missions[:len(files)]] == [str(p) for p in files]
    assert all(m.scenario is not None and m.error == "" for m in missions)
    tail = missions[len(files):]
    assert [m.seed for m in tail] == [40, 41, 42]
    assert [m.source for m in tail] == ["random:40", "random:41", "random:42"]
    # the same world the generator gives for that seed, in the real ocean
    assert tail[1].scenario == ocean_world(41)
    assert not tail[1].scenario.ocean.still and not tail[1].scenario.navigation.perfect


def test_a_file_that_does_not_validate_is_a_mission_that_says_which_field(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"name": "bad", "vehicle": {"speed": -1}}))
    (m,) = collect([str(bad)])
    assert m.scenario is None and m.name == "bad"
    assert "vehicle.speed" in m.error and str(bad) in m.error


def test_names_are_unique_and_fit_for_a_folder(tmp_path: Path):
    for k in range(3):
        (tmp_path / f"copy{k}.yaml").write_text(yaml.safe_dump({"name": "same name/x"}))
    missions = collect([str(tmp_path), str(tmp_path / "copy0.yaml")])
    names = [m.name for m in missions]
    assert len(set(names)) == len(names) == 4
    assert all("/" not in n and " " not in n for n in names)


@settings(max_examples=50)
@given(text=st.text(max_size=150))
def test_any_name_becomes_a_folder_name(text):
    name = safe_name(text)
    assert 1 <= len(name) <= 100 and name not in (".", "..")
    assert all(c.isascii() and (c.isalnum() or c in "._-") for c in name)


@pytest.mark.parametrize("inputs", [["no/such/file.yaml"], ["__EMPTY__"]])
def test_an_input_that_names_nothing_is_refused(tmp_path: Path, inputs):
    inputs = [str(tmp_path) if i == "__EMPTY__" else i for i in inputs]
    with pytest.raises(CampaignInputError):
        collect(inputs)
