"""The launch file: which services run, with which parameters, joined by which router."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from schemas.base import Model

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"

NAME_PATTERN = r"^[a-z][a-z0-9_\-]{0,63}$"


class RouterSpec(Model):
    """The router the launcher opens in its own process (no separate binary)."""

    listen: list[str] = Field(default_factory=lambda: [DEFAULT_ENDPOINT], min_length=1)


class ServiceSpec(Model):
    name: str = Field(pattern=NAME_PATTERN, description="instance name, unique in the file")
    service: str = Field(
        pattern=r"^([A-Za-z_][\w\-]*|[A-Za-z_][\w.]*:[A-Za-z_]\w*)$",
        description="an `auv.services` entry point name, or `package.module:Class`",
    )
    params: dict[str, Any] = Field(default_factory=dict, description="the service's parameters")
    restart: Literal["never", "on-failure", "always"] = "on-failure"
    max_restarts: int = Field(10, ge=0, description="then it is left stopped")
    restart_delay_s: float = Field(0.5, gt=0, description="first back-off, doubled each time")
    max_restart_delay_s: float = Field(10.0, gt=0)
    stable_after_s: float = Field(
        10.0, gt=0, description="a run this long resets the back-off and the restart count"
    )
    stop_timeout_s: float = Field(5.0, gt=0, description="SIGINT, then this long, then SIGTERM")
    ends_launch: bool = Field(
        False, description="when this service exits on its own, everything is stopped"
    )
    connect: list[str] | None = Field(
        default=None, description="endpoints to join instead of the launcher's router"
    )
    clock: Literal["sim", "wall"] | None = None
    nice: int = Field(0, ge=0, le=19, description="lower CPU priority of the service's worker "
                      "processes, for heavy computation that must not starve the control "
                      "loops; the service itself (its bus, compute lease, signals) keeps its own")
    env: dict[str, str] = Field(default_factory=dict)


class LaunchFile(Model):
    vehicle: str = Field("auv1", pattern=r"^[A-Za-z0-9_\-]{1,64}$")
    router: RouterSpec | None = Field(
        default_factory=RouterSpec,
        description="the router to open; null to join `connect` instead",
    )
    connect: list[str] = Field(
        default_factory=list, description="endpoints services join when there is no router here"
    )
    clock: Literal["sim", "wall"] = "sim"
    log_level: Literal["debug", "info", "warning", "error"] = "info"
    services: list[ServiceSpec] = Field(min_length=1)

    @model_validator(mode="after")
    def _consistent(self) -> LaunchFile:
        names = [s.name for s in self.services]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"services: duplicate name {dup[0]!r}")
        if self.router is None and not self.connect:
            raise ValueError("connect: needed when router is null (nothing to join)")
        return self
