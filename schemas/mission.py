"""The mission handler's progress, and what the backseat knows of its mission."""

from __future__ import annotations

from enum import StrEnum
from typing import Literal

from pydantic import Field

from schemas.base import Message, Model
from schemas.detection import DetectedTarget, DetectionReport
from schemas.nav import RelocationOutcome
from schemas.scenario import FrontseatSpec, Inspection, MultibeamSpec, Scenario, Survey, VehicleSpec


class Phase(StrEnum):
    WAITING = "waiting"  # the survey is still on
    HANDOVER = "handover"  # holding control with the straight-line path
    PLANNING = "planning"
    INSPECTING = "inspecting"
    FILLING = "filling"
    RETURNING = "returning"
    DONE = "done"


class MissionStatus(Message):
    """Where the backseat's mission extension is."""

    t_s: float = Field(ge=0)
    phase: Phase
    subareas_total: int = Field(ge=0)
    subareas_done: int = Field(ge=0)
    subareas_skipped: int = Field(default=0, ge=0)
    current: str | None = Field(default=None, description="label of the subarea being flown")
    planning: str | None = Field(default=None,
                                 description="label of the subarea whose paths are being planned")
    detail: str = Field(default="", max_length=500)
    unfinished: list[str] = Field(
        default_factory=list, description="what the mission could not do besides its skipped "
        "subareas, and why (a detection that never came): it is not complete")


class MissionSpec(Model):
    """What the backseat knows of its mission: the vehicle, the programmed survey, the sonar
    and the inspection settings. Never the ground truth (the seabed, the targets): those it
    must find."""

    vehicle: VehicleSpec = Field(default_factory=VehicleSpec)
    survey: Survey = Field(default_factory=Survey)
    multibeam: MultibeamSpec = Field(default_factory=MultibeamSpec)
    inspection: Inspection = Field(default_factory=Inspection)
    frontseat: FrontseatSpec = Field(default_factory=FrontseatSpec)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> MissionSpec:
        return cls(vehicle=scenario.vehicle, survey=scenario.survey,
                   multibeam=scenario.multibeam.as_known(), inspection=scenario.inspection,
                   frontseat=scenario.frontseat)


Point3 = tuple[float, float, float]


class SubareaState(Model):
    """One inspection pass or gap fill, and how far the mission has got with it."""

    label: str
    kind: Literal["inspect", "fill", "sight"] = Field(
        description="sight: a line beside a target, so the swath sees it again before its "
        "pass (when the navigation drifts)")
    ref_id: int
    lines: list[tuple[Point3, Point3]] = Field(description="straight lines to fly, in order")
    status: Literal["pending", "planned", "done", "skipped"] = "pending"
    reason: str = ""
    path_ids: list[str] = Field(default_factory=list, description="the follower paths of it")
    shift_m: tuple[float, float] = Field(
        (0.0, 0.0), description="m, the shift from the survey's frame its lines are made in: "
        "the drift estimate they were aimed with, or what a sighting measured")
    awaits_sighting: bool = Field(
        False, description="an inspection not planned until its sighting says where the target "
        "is now")


class DriftState(Model):
    """The backseat's estimate of its navigation's drift since the survey (a Kalman filter on
    a shift, the same for both axes' variance), with what went into it."""

    shift_m: tuple[float, float] = (0.0, 0.0)
    variance_m2: float = Field(0.0, ge=0, description="of each component, m^2")
    nav_variance_m2: float = Field(0.0, ge=0, description="the navigation's stated variance "
                                   "when last predicted, m^2")
    updates: int = Field(0, ge=0)
    relocations: list[RelocationOutcome] = Field(default_factory=list)
    survey_targets: list[DetectedTarget] = Field(
        default_factory=list, description="the targets as the survey's report saw them: what a "
        "sighting looks for, and what its shift is measured from")


class MissionCheckpoint(Model):
    """The mission handler's progress on disk, so that a restarted handler carries on."""

    mission_id: str | None = Field(None, description="the run it belongs to")
    handover_t_s: float | None = None
    detection: DetectionReport | None = None
    subareas: list[SubareaState] = Field(default_factory=list)
    mission_done: bool = False
    restarts: int = Field(default=0, ge=0, description="times the handler resumed from it")
    unfinished: list[str] = Field(default_factory=list,
                                  description="what it could not do, and why")
    drift: DriftState | None = Field(None, description="None: the navigation states no "
                                     "uncertainty worth looking again for")


class MissionSetup(Model):
    """What `auv run` tells each service of the mission about to be flown; a service turns
    it into its own parameters (its `mission_params`), so the mission application names no
    service and no parameter."""

    name: str = Field(description="the scenario's name: the run's files are named after it")
    mission_id: str = Field(description="this run's own id: a checkpoint of another is not "
                            "resumed")
    scenario_file: str = Field(description="absolute path of the scenario YAML")
    spec: MissionSpec
    speed: float = Field(gt=0, description="the most the mission clock may run, x real time")
    run_dir: str = Field(description="where the run's files go")
    crew: list[str] = Field(default_factory=list,
                            description="the other services and `auv run` itself: the vehicle "
                            "dives once they are all up")

    def file(self, what: str, ext: str = "json") -> str:
        """The run's file for `what` (timeline, trajectory, checkpoint): `<name>.<what>.json`."""
        return f"{self.run_dir.rstrip('/')}/{self.name}.{what}.{ext}"
