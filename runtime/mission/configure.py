"""Configuring a launch file's services for one mission: each service class that takes part
in a mission says which of its parameters come from it (`mission_params`), so this module
names no service and no parameter key."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from runtime import plugins
from schemas.launch import LaunchFile, ServiceSpec
from schemas.mission import MissionSetup, MissionSpec
from schemas.scenario import Scenario

# The name `auv run` is seen by (the frontseat waits for it, the monitor lists it).
PRESENCE = "run"


def mission_setup(launch: LaunchFile, scenario: Scenario, scenario_file: Path, speed: float,
                  run_dir: Path, mission_id: str) -> MissionSetup:
    return MissionSetup(
        name=scenario.name, mission_id=mission_id, scenario_file=str(scenario_file.resolve()),
        spec=MissionSpec.from_scenario(scenario), speed=speed, run_dir=str(run_dir),
        crew=[*(s.name for s in launch.services), PRESENCE])


def configure_services(launch: LaunchFile, setup: MissionSetup) -> LaunchFile:
    """The launch file with each service given its part of the mission; what the launch file
    itself says of a parameter gives way to the mission's. plugins.ServiceNotFound when the
    launch file names a service that is not installed."""
    services = []
    for spec in launch.services:
        params: dict[str, Any] = dict(spec.params)
        # Each is told of the others, not of itself.
        params.update(plugins.load(spec.service).mission_params(setup.model_copy(
            update={"crew": [c for c in setup.crew if c != spec.name]})))
        services.append(spec.model_copy(update={"params": params}))
    return launch.model_copy(update={"services": services})


def with_recorder(launch: LaunchFile, record_file: Path, scene: bool = False) -> LaunchFile:
    """One more service, started first and stopped last, so it hears the whole mission;
    `scene`: it also writes the scene for Foxglove."""
    recorder = ServiceSpec(name="recorder", service="recorder",
                           params={"out": str(record_file.resolve()), "foxglove": scene},
                           restart="never")
    return launch.model_copy(update={"services": [recorder, *launch.services]})
