"""Reading files into models with errors a person can act on: the file, the field, the problem."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ValidationError

M = TypeVar("M", bound=BaseModel)

_NICER = {
    "extra_forbidden": "unknown field",
    "missing": "required field is missing",
}


class FileError(Exception):
    """A file that cannot be used; the message is one line, fit for the terminal."""


def field_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def describe(exc: ValidationError) -> str:
    """One line: every problem as `field.path: message`, separated by '; '."""
    parts = []
    for err in exc.errors(include_url=False):
        msg = _NICER.get(err["type"], err["msg"])
        msg = msg.removeprefix("Value error, ")
        where = field_path(tuple(err["loc"]))
        parts.append(f"{where}: {msg}" if where else msg)
    return "; ".join(parts)


def load_yaml(model: type[M], path: str | Path) -> M:
    """Parse a YAML file into `model`, or raise FileError naming what is wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "invalid syntax"
        raise FileError(f"{path}: not valid YAML{where}: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise FileError(f"{path}: expected a mapping of fields, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise FileError(f"{path}: {describe(exc)}") from None


def load_json(model: type[M], path: str | Path) -> M:
    """Parse a JSON file (one this project wrote) into `model`, or raise FileError."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FileError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        return model.model_validate_json(data)
    except ValidationError as exc:
        raise FileError(f"{path}: {describe(exc)}") from None
