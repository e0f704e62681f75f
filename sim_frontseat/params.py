"""What every simulator service is given first: the scenario, as a file or inline."""

from __future__ import annotations

from pydantic import Field, model_validator

from schemas.base import Model
from schemas.files import FileError, load_yaml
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
