"""The mission handler's checkpoint file: written whole and atomically at every change, so
that a handler killed at any moment leaves the last good state behind."""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from runtime.files import write_atomically
from schemas.files import FileError, describe
from schemas.mission import MissionCheckpoint


def save_checkpoint(path: str | Path, state: MissionCheckpoint) -> None:
    write_atomically(path, state.model_dump_json())


def load_checkpoint(path: str | Path) -> MissionCheckpoint:
    path = Path(path)
    try:
        return MissionCheckpoint.model_validate_json(path.read_bytes())
    except OSError as exc:
        raise FileError(f"{path}: cannot read: {exc.strerror}") from None
    except ValidationError as exc:
        raise FileError(f"{path}: {describe(exc)}") from None
