"""The survey's soundings as the detector keeps them: which pings it takes, until the cut.

A reference per ping and one concatenation at the end, so that keeping a survey costs no
copies while it runs.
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


class SurveySoundings:
    """The soundings of the survey's pings, up to `max_soundings`, until `cut()`."""

    def __init__(self, max_range_m: float, max_soundings: int) -> None:
        self.max_range_m = max_range_m
        self.max_soundings = max_soundings
        self.chunks: list[np.ndarray] = []
        self.count = 0
        self.refused = 0
        self.is_cut = False

    def add(self, ping: MultibeamPing) -> Taken:
        if self.is_cut:
            return Taken(False)  # the backseat's own passes are not the survey's
        why = plausible(ping, self.max_range_m)
        if why is not None:
            self.refused += 1
            return Taken(False, why)
        if self.count + len(ping.soundings) > self.max_soundings:
            self.refused += 1
            return Taken(False)
        self.chunks.append(ping.soundings)
        self.count += len(ping.soundings)
        return Taken(True)

    @property
    def pings(self) -> int:
        return len(self.chunks)

    def cut(self) -> np.ndarray:
        """Stop taking pings; every sounding kept, (N, 3), and the store emptied."""
        self.is_cut = True
        soundings = (np.concatenate(self.chunks) if self.chunks
                     else np.zeros((0, 3), np.float32))
        self.chunks = []
        return soundings
