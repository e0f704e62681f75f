"""The pings the detector takes, until a worker takes them: kept as they come (a reference
each, no copies), checked for plausibility, each ping number once (a restarted detector hears
the newest pings again from the bus's history), up to a limit, and handed over in ping order
up to a given ping (the survey's last) or all of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.multibeam import MultibeamPing


def plausible(ping: MultibeamPing, max_range_m: float) -> str | None:
    """Why a well-formed ping still cannot be right, or None."""
    if ping.soundings.shape[0] > ping.beams:
        return f"{ping.soundings.shape[0]} soundings from {ping.beams} beams"
    if ping.soundings.shape[0]:
        origin = np.array([ping.north_m, ping.east_m, ping.depth_m], dtype=np.float32)
        reach = np.linalg.norm(ping.soundings - origin, axis=1).max()
        if reach > max_range_m * 1.05 + 1.0:
            return f"a sounding {reach:.0f} m away, beyond the sonar's {max_range_m:g} m"
    return None


@dataclass(frozen=True)
class Taken:
    """What became of one ping: kept, or not, and why it was refused when it cannot be right
    (the other refusals, a full store, need no word each)."""

    kept: bool
    implausible: str | None = None
    again: bool = False  # a ping already kept, heard again (the bus's history after a restart)


class PingBuffer:
    """The soundings of the pings taken, up to `max_soundings` over the whole mission."""

    def __init__(self, max_range_m: float, max_soundings: int) -> None:
        self.max_range_m = max_range_m
        self.max_soundings = max_soundings
        self.waiting: list[tuple[int, np.ndarray]] = []  # (seq, soundings) not yet taken
        self.count = 0  # soundings kept in all
        self.pings = 0  # pings kept in all
        self.refused = 0
        self.last_seq = 0  # the highest ping number seen, kept or not
        self.kept_seqs: set[int] = set()

    def add(self, ping: MultibeamPing) -> Taken:
        self.last_seq = max(self.last_seq, ping.seq)
        why = plausible(ping, self.max_range_m)
        if why is not None:
            self.refused += 1
            return Taken(False, why)
        if ping.seq in self.kept_seqs:
            return Taken(False, again=True)
        if self.count + len(ping.soundings) > self.max_soundings:
            self.refused += 1
            return Taken(False)
        self.keep(ping.seq, ping.soundings)
        return Taken(True)

    def keep(self, seq: int, soundings: np.ndarray) -> None:
        """Keep a ping's soundings as they are (one taken before, as from a spool)."""
        self.last_seq = max(self.last_seq, seq)
        self.kept_seqs.add(seq)
        self.waiting.append((seq, soundings))
        self.count += len(soundings)
        self.pings += 1

    def waiting_up_to(self, up_to_seq: int | None) -> bool:
        """Whether any sounding of the pings up to `up_to_seq` (all: None) waits."""
        return any(len(s) for seq, s in self.waiting if up_to_seq is None or seq <= up_to_seq)

    @property
    def waiting_soundings(self) -> int:
        return sum(len(s) for _, s in self.waiting)

    def take(self, up_to_seq: int | None = None) -> np.ndarray:
        """The waiting soundings (N, 3) of pings up to `up_to_seq` (all: None), in ping order;
        later ones keep waiting."""
        if up_to_seq is None:
            taken, self.waiting = self.waiting, []
        else:
            taken = [w for w in self.waiting if w[0] <= up_to_seq]
            self.waiting = [w for w in self.waiting if w[0] > up_to_seq]
        taken.sort(key=lambda w: w[0])
        if not taken:
            return np.zeros((0, 3), np.float32)
        return np.concatenate([s for _, s in taken])
