"""What every simulator service is given first: the scenario, as a file or inline; and what a
frontseat is given besides."""

from __future__ import annotations

from typing import Any

from pydantic import Field, model_validator

from schemas.base import Model
from schemas.files import FileError, load_yaml
from schemas.mission import MissionSetup
from schemas.scenario import Scenario


class ScenarioParams(Model):
    scenario_file: str | None = Field(None, description="scenario YAML (design 4.2)")
    scenario: Scenario | None = Field(None, description="the scenario itself, instead")

    @model_validator(mode="after")
    def _one_scenario(self) -> ScenarioParams:
        if (self.scenario is None) == (self.scenario_file is None):
            raise ValueError("give exactly one of scenario_file and scenario")
        if self.scenario is None:
            try:
                self.scenario = load_yaml(Scenario, self.scenario_file)
            except FileError as exc:
                raise ValueError(str(exc)) from None
        return self


class VehicleRecordParams(ScenarioParams):
    """A frontseat's (ours, or the DUNE bridge): where it writes the vehicle's record, and
    whom it waits for before the dive."""

    timeline: str | None = Field(None, description="where to write the timeline JSON")
    trajectory: str | None = Field(
        None, description="where to write the vehicle's own log: [[t, north, east, depth, "
        "altitude, heading_deg], ...] at 1 Hz mission time, from dive to surfacing")
    navigation: str | None = Field(
        None, description="where to write the vehicle's navigation: where it believed it was "
        "at the trajectory's times, and whether the trajectory is the truth (JSON)")
    flown: str | None = Field(
        None, description="where to write the extremes flown (design 4.3's limits), JSON")
    wait_for: list[str] = Field(
        default_factory=list, description="services to wait for on the surface before diving")
    wait_timeout_s: float = Field(60.0, gt=0, description="then dive anyway, wall s")

    @staticmethod
    def of_mission(setup: MissionSetup) -> dict[str, Any]:
        return {"scenario_file": setup.scenario_file, "timeline": setup.file("timeline"),
                "trajectory": setup.file("trajectory"), "flown": setup.file("flown"),
                "navigation": setup.file("navigation"),
                "wait_for": setup.crew}
