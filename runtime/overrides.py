"""`--set NAME.PARAM=VALUE`: one service parameter of a launch file changed for one run, so
that an operator tries a setting without writing a launch file. The value is YAML (`false`,
`2.5`, `[1, 2]`); the name and the value are checked against the service's own parameters
before anything starts."""

from __future__ import annotations

from typing import Any

import yaml
from pydantic import TypeAdapter, ValidationError

from runtime.launch import service_classes
from schemas.launch import LaunchFile


def parse(text: str) -> tuple[str, str, Any]:
    """`NAME.PARAM=VALUE` as (name, param, value); ValueError naming what is wrong."""
    where, eq, raw = text.partition("=")
    name, dot, param = where.partition(".")
    if not (eq and dot and name and param):
        raise ValueError(f"--set {text}: give SERVICE.PARAM=VALUE, e.g. mission.relocate=false")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise ValueError(f"--set {text}: the value is not YAML ({exc.problem})") from None
    return name, param, value


def with_params(launch: LaunchFile, sets: list[str]) -> LaunchFile:
    """The launch file with each `--set` applied, every one checked first."""
    if not sets:
        return launch
    classes = service_classes(launch)
    specs = {s.name: s for s in launch.services}
    changed = {name: dict(spec.params) for name, spec in specs.items()}
    for text in sets:
        name, param, value = parse(text)
        if name not in specs:
            raise ValueError(f"--set {text}: no service named {name!r} in the launch file "
                             f"(there are {', '.join(sorted(specs))})")
        fields = classes[name].Params.model_fields
        if param not in fields:
            raise ValueError(f"--set {text}: {name} has no parameter {param!r}")
        try:
            value = TypeAdapter(fields[param].annotation).validate_python(value)
        except ValidationError as exc:
            raise ValueError(f"--set {text}: {exc.errors()[0]['msg']}") from None
        changed[name][param] = value
    return launch.model_copy(update={"services": [
        s.model_copy(update={"params": changed[s.name]}) for s in launch.services]})
