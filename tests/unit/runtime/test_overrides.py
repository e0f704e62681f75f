"""`--set SERVICE.PARAM=VALUE`: a launch file's parameter changed for one run, checked first."""

from __future__ import annotations

import pytest

from runtime.mission.paths import DEFAULT_LAUNCH, find
from runtime.overrides import parse, with_params
from schemas.files import load_yaml
from schemas.launch import LaunchFile

pytestmark = pytest.mark.unit


def launch() -> LaunchFile:
    return load_yaml(LaunchFile, find(DEFAULT_LAUNCH))


def test_a_setting_reaches_that_service_only_and_the_others_keep_theirs():
    before = launch()
    after = with_params(before, ["mission.relocate=false", "follower.lookahead_m=30"])
    by = {s.name: s.params for s in after.services}
    assert by["mission"]["relocate"] is False
    assert by["follower"]["lookahead_m"] == 30.0
    assert by["mission"]["plan_budget_s"] == {s.name: s.params for s in before.services}[
        "mission"]["plan_budget_s"]
    assert by["planner"] == {s.name: s.params for s in before.services}["planner"]


@pytest.mark.parametrize(("text", "says"), [
    ("mission.relocate", "SERVICE.PARAM=VALUE"),
    ("relocate=false", "SERVICE.PARAM=VALUE"),
    ("pilot.relocate=false", "no service named 'pilot'"),
    ("mission.relocat=false", "no parameter 'relocat'"),
    ("mission.plan_budget_s=soon", "mission.plan_budget_s=soon"),
])
def test_a_wrong_setting_is_refused_in_one_line_that_names_it(text, says):
    with pytest.raises(ValueError) as err:
        with_params(launch(), [text])
    assert says in str(err.value) and "\n" not in str(err.value)


def test_values_are_yaml():
    assert parse("mission.relocate=false") == ("mission", "relocate", False)
    assert parse("planner.workers=2") == ("planner", "workers", 2)
