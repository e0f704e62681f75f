"""Foxglove's own JSON Schemas of its well-known messages, as its npm package `@foxglove/schemas`
publishes them: what the scene we draw is checked against, rather than our models of it.

Fetched once with npm (the registry is reachable from CI) and kept in the cache, by schema
name (`foxglove.SceneUpdate`)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema

PACKAGE = "@foxglove/schemas@2.1.0"
DUMP = ("const s = require('@foxglove/schemas/jsonschema'); const o = {};"
        "for (const [k, v] of Object.entries(s)) o[v.title || k] = v;"
        "process.stdout.write(JSON.stringify(o));")


def _cache_file() -> Path:
    root = Path(os.environ.get("AUV_CACHE", Path.home() / ".cache" / "auv"))
    return root / f"foxglove-schemas-{PACKAGE.rsplit('@', 1)[1]}.json"


@cache
def published() -> dict[str, dict[str, Any]]:
    path = _cache_file()
    if not path.exists():
        npm, node = shutil.which("npm"), shutil.which("node")
        if npm is None or node is None:
            raise AssertionError(f"checking against {PACKAGE} needs node and npm on PATH")
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([npm, "install", "--prefix", tmp, "--no-audit", "--no-fund",
                            "--silent", PACKAGE], check=True, timeout=600, capture_output=True)
            out = subprocess.run([node, "-e", DUMP], cwd=tmp, check=True, timeout=60,
                                 capture_output=True).stdout
        path.parent.mkdir(parents=True, exist_ok=True)
        part = path.with_suffix(f".{os.getpid()}.part")
        part.write_bytes(out)
        part.replace(path)  # whole or not at all, even with two workers fetching it
    return json.loads(path.read_text())


@cache
def _validator(schema_name: str) -> jsonschema.Draft202012Validator:
    schema = published()[schema_name]
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def check(schema_name: str, message: dict[str, Any]) -> None:
    """Raise jsonschema's ValidationError if `message` breaks Foxglove's schema of that name."""
    _validator(schema_name).validate(message)
