"""The house's rules, checked by walking the imports: the framework knows no AUV message,
imports flow one way, algorithms never touch the bus."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

from schemas.base import Model
from schemas.monitor import MonitorSnapshot
from schemas.report import MissionReport
from schemas.scenario import Scenario
from schemas.system import SYSTEM_TOPICS
from schemas.topics import QUERIES, TOPICS

REPO = Path(__file__).resolve().parents[3]
OURS = ("runtime", "schemas", "services", "sim_frontseat", "dune_frontseat", "scoring",
        "campaign")
# The command line reaches every layer (lazily, per command); it is not part of the core.
COMMAND_LINE = {"runtime.cli", "runtime.__main__"}


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules_in(package: str) -> dict[str, Path]:
    return {module_name(p): p for p in (REPO / package).rglob("*.py")}


ALL = {k: v for pkg in OURS for k, v in modules_in(pkg).items()}


# The sources do not change during a run: each is parsed once, not once per test that walks
# through it (walking every module's imports afresh took most of this file's time).
@functools.cache
def imports_of(name: str) -> frozenset[str]:
    """Every module of ours that `name` imports, at the top or inside a function."""
    tree = ast.parse(ALL[name].read_text())
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in ALL}
    return frozenset(found)


@functools.cache
def reachable(start: str) -> frozenset[str]:
    seen: set[str] = set()
    todo = [start]
    while todo:
        m = todo.pop()
        for dep in imports_of(m):
            # importing a.b.c runs a and a.b too
            parts = dep.split(".")
            for i in range(1, len(parts) + 1):
                parent = ".".join(parts[:i])
                if parent in ALL and parent not in seen:
                    seen.add(parent)
                    todo.append(parent)
    return frozenset(seen)


@functools.cache
def auv_schema_modules() -> frozenset[str]:
    """The modules that define the vehicle's messages: the types of every topic and query
    that is not the framework's own, the mission's files, and every model they are made of."""
    system = {t.type for t in SYSTEM_TOPICS}
    roots = [t.type for t in TOPICS.values() if t.type not in system]
    roots += [q.request for q in QUERIES.values()] + [q.reply for q in QUERIES.values()]
    roots += [Scenario, MissionReport, MonitorSnapshot]  # and the mission's own files
    seen: set[type] = set()
    todo = list(roots)
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.add(cls)
        for f in cls.model_fields.values():
            for arg in _types_in(f.annotation):
                if isinstance(arg, type) and issubclass(arg, Model):
                    todo.append(arg)
    return frozenset({c.__module__ for c in seen} | {"schemas.topics"})


def _types_in(annotation) -> list:
    args = getattr(annotation, "__args__", None)
    if not args:
        return [annotation]
    out = []
    for a in args:
        out += _types_in(a)
    return out


FRAMEWORK = sorted(m for m in modules_in("runtime")
                   if m.count(".") <= 1 and m not in COMMAND_LINE
                   and not m.startswith(("runtime.tools", "runtime.mission")))


def test_the_framework_is_what_the_design_says():
    # the core of design 2, and nothing of the tools or the mission among it
    for core in ("bus", "codec", "channel", "clock", "service", "runner", "launch", "security",
                 "log"):
        assert f"runtime.{core}" in FRAMEWORK
    assert len(auv_schema_modules()) >= 8  # nav, planning, detection, ... really found


@pytest.mark.parametrize("module", FRAMEWORK)
def test_no_framework_module_reaches_an_auv_message(module):
    bad = reachable(module) & (auv_schema_modules() | {m for m in ALL if m.startswith(
        ("services", "sim_frontseat", "dune_frontseat", "runtime.tools", "runtime.mission"))})
    assert not bad, f"{module} imports {sorted(bad)}"


@pytest.mark.parametrize("module", sorted(modules_in("schemas")))
def test_schemas_import_nothing_else_of_ours(module):
    assert all(m.startswith("schemas") for m in imports_of(module)), module


# The layers, each with the layers it may import (besides its own modules). A service is a
# layer of its own: services never import each other. The frontseat's protocol (what any
# frontseat is) and the simulated payload (the world and sensors DUNE flies over, having none
# of its own) are the parts of the simulator that the DUNE bridge may use; the simulator's
# vehicle physics is not.
LAYERS: dict[str, frozenset[str]] = {
    "schemas": frozenset(),
    "runtime": frozenset({"schemas"}),
    "runtime.tools": frozenset({"schemas", "runtime"}),
    "runtime.mission": frozenset({"schemas", "runtime", "runtime.tools"}),
    # The command line finds the application's commands (`auv run`, `auv frontseat`) and the
    # frontseats by entry point: it knows neither.
    "runtime.cli": frozenset({"schemas", "runtime", "runtime.tools"}),
    "services": frozenset({"schemas", "runtime", "runtime.tools"}),
    "sim_frontseat.protocol": frozenset({"schemas", "runtime"}),
    "sim_frontseat.payload": frozenset({"schemas", "runtime", "sim_frontseat.protocol"}),
    "sim_frontseat": frozenset({"schemas", "runtime", "sim_frontseat.protocol",
                                "sim_frontseat.payload"}),
    "dune_frontseat": frozenset({"schemas", "runtime", "sim_frontseat.protocol",
                                 "sim_frontseat.payload"}),
    # Scoring in truth holds a report against the world the simulator knows: its payload's
    # world and sonar, never its physics. No layer but a campaign's may import it (tests and
    # bench do).
    "scoring": frozenset({"schemas", "runtime", "sim_frontseat.protocol",
                          "sim_frontseat.payload"}),
    # A campaign flies `auv run`s (as processes, never importing a service) over the random
    # worlds of the simulator, and scores them: the one layer that may import scoring.
    "campaign": frozenset({"schemas", "runtime", "scoring", "sim_frontseat",
                           "sim_frontseat.protocol", "sim_frontseat.payload"}),
}
# Package modules (`__init__`) that importing a module of a layer runs: no layer of their own.
PACKAGES = {"runtime", "services", "sim_frontseat"}


def layer(module: str) -> str:
    """The layer a module is in; for a service, `services.NAME` (its own)."""
    if module in COMMAND_LINE:
        return "runtime.cli"
    for name in sorted(LAYERS, key=len, reverse=True):
        if module == name or module.startswith(name + "."):
            return name if name != "services" else ".".join(module.split(".")[:2])
    raise AssertionError(f"{module} is in no layer")


def allowed(importer: str, imported: str) -> bool:
    """Whether `importer` may import `imported`: its own layer, or one its layer may."""
    if imported in PACKAGES:
        return True
    mine, theirs = layer(importer), layer(imported)
    if mine == theirs:
        return True
    may = LAYERS["services" if mine.startswith("services.") else mine]
    if theirs.startswith("services.") or theirs not in may:
        return False
    # The payload's service is a shell of its own, for frontseats of someone else's.
    return not (mine == "dune_frontseat" and imported == "sim_frontseat.payload.service")


@pytest.mark.parametrize(("importer", "imported"), [
    ("runtime.cli", "dune_frontseat.dune"), ("runtime.cli", "sim_frontseat.service"),
    ("runtime.cli", "services.planner"), ("runtime.bus", "runtime.mission.run"),
    ("runtime.bus", "runtime.tools.record"), ("runtime.mission.run", "runtime.cli"),
    ("runtime.mission.run", "dune_frontseat.cli"), ("runtime.cli", "runtime.mission.cli"),
    ("runtime.tools.scene", "runtime.mission.run"),
    ("schemas.nav", "runtime.bus"), ("services.planner.service", "services.detector.detect"),
    ("services.detector.detect", "sim_frontseat.world"),
    ("sim_frontseat.frontseat", "services.planner"),
    ("sim_frontseat.protocol.modes", "sim_frontseat.vehicle"),
    ("sim_frontseat.protocol.envelope", "sim_frontseat.payload.world"),
    ("sim_frontseat.payload.world", "sim_frontseat.vehicle"),
    ("dune_frontseat.service", "sim_frontseat.vehicle"),
    ("dune_frontseat.service", "sim_frontseat.simulation"),
    ("dune_frontseat.service", "sim_frontseat.payload.service"),
    ("runtime.service", "dune_frontseat.dune"),
    ("runtime.mission.run", "scoring.score"), ("sim_frontseat.frontseat", "scoring.score"),
    ("services.detector.detect", "scoring.targets"), ("scoring.score", "sim_frontseat.vehicle"),
    ("scoring.coverage", "runtime.mission.coverage"), ("scoring.score", "services.planner"),
    ("campaign.run", "services.planner.service"), ("scoring.score", "campaign.table"),
    ("runtime.mission.run", "campaign.run"),
])
def test_an_import_up_the_layers_or_across_services_is_refused(importer, imported):
    assert not allowed(importer, imported)


def test_imports_down_the_layers_are_allowed():
    assert allowed("runtime.cli", "runtime.tools.replay")
    assert allowed("runtime.mission.cli", "runtime.commands")
    assert allowed("dune_frontseat.service", "sim_frontseat.protocol.envelope")
    assert allowed("dune_frontseat.service", "sim_frontseat.payload.payload")
    assert allowed("sim_frontseat.service", "sim_frontseat.vehicle")
    assert allowed("services.planner.service", "runtime.service")
    assert allowed("scoring.coverage", "sim_frontseat.payload.world")


@pytest.mark.parametrize("module", sorted(ALL))
def test_every_import_runs_down_the_layers(module):
    # directly, and through everything it imports in turn
    bad = sorted(d for d in imports_of(module) if not allowed(module, d))
    assert not bad, f"{module} ({layer(module)}) imports {bad}"
    bad = sorted(d for d in reachable(module) if layer(d) != layer(module)
                 and d not in PACKAGES and not allowed(module, d))
    assert not bad, f"{module} ({layer(module)}) reaches {bad}"


@pytest.mark.parametrize("module", sorted(m for m in ALL if m.startswith(
    ("services", "sim_frontseat", "dune_frontseat", "scoring", "campaign"))))
def test_only_the_shells_touch_the_bus(module):
    # A command (`cli`) serves over the bus as a service's shell does.
    is_shell = module.endswith((".service", ".cli")) or module.endswith("__init__")
    bus_parts = {"runtime.bus", "runtime.service", "runtime.runner", "runtime.tasks"}
    if not is_shell:
        assert not (reachable(module) & bus_parts), f"{module} is an algorithm but uses the bus"
