"""The detector's spool: every sounding it kept and every step of its detection, appended to a
file in the run's directory, so that a restarted detector has the whole mission and carries
on where the dead one was: its soundings up to its last report in one update give the same
planes and targets (an update equals a batch detection over the same soundings), and the ids
recorded with that report give them the same ids.

Append-only records, each `type (1 byte) | length (4) | payload | crc32 of payload (4)`:
`P` a ping kept (its seq, then its soundings as float32 rows), `F` one update of the
detection (the pings taken, as JSON), `R` a report published (its seq, time, pass, the ids it
found first, and every target's id and box as they stood after it). Each record is written
with one `write`, so a process killed at any moment leaves at most one torn record at the
end: reading stops there, and the file is cut back to its last whole record before anything
is appended.
"""

from __future__ import annotations

import json
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

_HEAD = struct.Struct("<cI")
_CRC = struct.Struct("<I")
_SEQ = struct.Struct("<q")


@dataclass
class Replay:
    """What a spool holds, in the order it was written."""

    pings: int = 0
    soundings: int = 0
    records: list[tuple[str, Any]] = field(default_factory=list)  # ("P", (seq, rows)) ...
    torn_bytes: int = 0  # cut from the end: a record the dead process did not finish


class Spool:
    """`Spool.open(path)` reads what is there (a Replay) and appends from then on."""

    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self._fd = fd

    @classmethod
    def open(cls, path: str | Path) -> tuple[Spool, Replay]:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        replay = read(path)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
        good = os.fstat(fd).st_size - replay.torn_bytes
        os.ftruncate(fd, good)
        os.lseek(fd, good, os.SEEK_SET)
        return cls(path, fd), replay

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def _append(self, kind: bytes, payload: bytes) -> None:
        record = memoryview(_HEAD.pack(kind, len(payload)) + payload
                            + _CRC.pack(zlib.crc32(payload)))
        while record:  # a short write (a full disk) raises rather than leave a torn record
            written = os.write(self._fd, record)
            if written == 0:
                raise OSError(f"{self.path}: nothing written")
            record = record[written:]

    def ping(self, seq: int, soundings: np.ndarray) -> None:
        rows = np.ascontiguousarray(soundings, dtype=np.float32)
        self._append(b"P", _SEQ.pack(seq) + rows.tobytes())

    def feed(self, up_to_seq: int | None, report: bool,
             shift_m: tuple[float, float] | None = None) -> None:
        rec: dict = {"up_to": up_to_seq, "report": report}
        if shift_m is not None:
            rec["shift"] = list(shift_m)  # filed back into the survey's frame by this
        self._append(b"F", json.dumps(rec).encode())

    def report(self, seq: int, t_s: float, during: str, new_ids: list[int],
               ids: dict | None = None) -> None:
        """A report published; `ids`: the targets' ids as they stood after it (what a
        restart needs to give the same targets the same ids)."""
        rec = {"seq": seq, "t_s": t_s, "during": during, "new": new_ids}
        if ids is not None:
            rec["ids"] = ids
        self._append(b"R", json.dumps(rec).encode())


def read(path: Path) -> Replay:
    """Every whole record of a spool; a torn or corrupt tail is counted, not read."""
    replay = Replay()
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return replay
    at = 0
    while at + _HEAD.size <= len(data):
        kind, size = _HEAD.unpack_from(data, at)
        end = at + _HEAD.size + size + _CRC.size
        if end > len(data):
            break
        payload = data[at + _HEAD.size:end - _CRC.size]
        if _CRC.unpack_from(data, end - _CRC.size)[0] != zlib.crc32(payload):
            break
        if kind == b"P":
            seq = _SEQ.unpack_from(payload)[0]
            rows = np.frombuffer(payload[_SEQ.size:], dtype=np.float32).reshape(-1, 3)
            replay.records.append(("P", (seq, rows)))
            replay.pings += 1
            replay.soundings += len(rows)
        elif kind in (b"F", b"R"):
            replay.records.append((kind.decode(), json.loads(payload)))
        else:
            break
        at = end
    replay.torn_bytes = len(data) - at
    return replay
