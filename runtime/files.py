"""Writing files so that a reader never sees half of one: to a temporary name, then renamed."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomically(path: str | Path, text: str | bytes) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        if isinstance(text, bytes):
            tmp.write_bytes(text)
        else:
            tmp.write_text(text)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a half-written file is never left behind
        raise
    return path
