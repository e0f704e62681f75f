"""The house's naming rules, checked by reading the code: a constant that counts seconds says
which clock it counts (wall or mission: in a simulation the two differ by 50 times or more),
and a class or type name means one thing across the code."""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("runtime", "schemas", "services", "sim_frontseat", "dune_frontseat", "scoring",
            "campaign")
FILES = sorted(p for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py"))
CONSTANT = re.compile(r"^_?[A-Z][A-Z0-9_]*$")
TYPE_NAME = re.compile(r"^[A-Z][a-z0-9]+(?:[A-Z][a-z0-9]*)*$")  # CapWords


def module_level_names(path: Path) -> list[tuple[str, ast.stmt]]:
    out = []
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign):
            out += [(t.id, node) for t in node.targets if isinstance(t, ast.Name)]
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.append((node.target.id, node))
        elif isinstance(node, ast.ClassDef):
            out.append((node.name, node))
    return out


def seconds_constants() -> list[tuple[str, str]]:
    return [(f"{p.relative_to(REPO)}", name) for p in FILES for name, node in module_level_names(p)
            if not isinstance(node, ast.ClassDef) and CONSTANT.match(name)
            and name.endswith("_S")]


def test_the_check_sees_the_constants():
    # both clocks are in use: the check below is not vacuous
    names = [n for _, n in seconds_constants()]
    assert any(n.endswith("_WALL_S") for n in names)
    assert any(n.endswith("_MISSION_S") for n in names)


@pytest.mark.parametrize(("module", "name"), seconds_constants())
def test_a_constant_in_seconds_names_its_clock(module, name):
    assert name.endswith(("_WALL_S", "_MISSION_S")), (
        f"{module}: {name} counts seconds of which clock? End it in _WALL_S or _MISSION_S")


def meaning(node: ast.stmt) -> str | None:
    """A class is a meaning of its own; an alias means what it is set to (a TypeVar is a
    module's own placeholder, and means nothing beyond it)."""
    if isinstance(node, ast.ClassDef):
        return f"class {node.name} of its own"
    value = node.value if isinstance(node, ast.Assign | ast.AnnAssign) else None
    if value is None or (isinstance(value, ast.Call) and ast.unparse(value.func) == "TypeVar"):
        return None
    return ast.unparse(value)


def test_a_class_or_type_name_has_one_meaning():
    where: dict[str, dict[str, str]] = defaultdict(dict)  # name: {file: meaning}
    for p in FILES:
        for name, node in module_level_names(p):
            what = meaning(node) if TYPE_NAME.match(name) else None
            if what is not None:
                where[name][str(p.relative_to(REPO))] = what
    assert len(where) > 50  # really found the classes
    twice = {name: files for name, files in where.items()
             if len(files) > 1 and (len(set(files.values())) > 1 or any(
                 m.startswith("class ") for m in files.values()))}
    assert not twice, twice
