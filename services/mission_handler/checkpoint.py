"""The mission handler's checkpoint file: written whole and atomically at every change, so
that a handler killed at any moment leaves the last good state behind."""

from __future__ import annotations

from pathlib import Path

from runtime.files import write_atomically
from schemas.files import load_json
from schemas.mission import MissionCheckpoint


def save_checkpoint(path: str | Path, state: MissionCheckpoint) -> None:
    write_atomically(path, state.model_dump_json())


def load_checkpoint(path: str | Path) -> MissionCheckpoint:
    return load_json(MissionCheckpoint, path)
