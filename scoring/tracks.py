"""The report's two tracks as arrays: the truth it flew (trajectory) and where the vehicle
believed it was (navigation), and the horizontal error between them: its drift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.report import MissionReport
from schemas.score import DriftScore


@dataclass(frozen=True)
class Track:
    t_s: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    depth_m: np.ndarray
    heading_rad: np.ndarray  # unwrapped, so that it interpolates through north
    nav_error_m: np.ndarray | None  # |navigation - truth| horizontal at t_s; None: no rows

    @classmethod
    def of(cls, report: MissionReport) -> Track:
        rows = np.asarray([(*r[:4], r[5]) for r in report.trajectory], dtype=float)
        rows = rows.reshape(-1, 5)
        t = rows[:, 0]
        error = None
        if report.navigation and len(t):
            nav = np.asarray(report.navigation, dtype=float)
            # The rows are at the trajectory's times; interpolating keeps it right if not.
            n = np.interp(t, nav[:, 0], nav[:, 1])
            e = np.interp(t, nav[:, 0], nav[:, 2])
            error = np.hypot(n - rows[:, 1], e - rows[:, 2])
        return cls(t, rows[:, 1], rows[:, 2], rows[:, 3], np.unwrap(np.radians(rows[:, 4])),
                   error)

    def nav_error_at(self, t_s: float | None) -> float:
        """The navigation's error at mission time t_s (interpolated between rows); 0 without
        navigation rows. Unknown time: the largest error of the mission, the most it can be."""
        if self.nav_error_m is None or not len(self.nav_error_m):
            return 0.0
        if t_s is None:
            return float(self.nav_error_m.max())
        return float(np.interp(t_s, self.t_s, self.nav_error_m))

    def length_m(self) -> float:
        """Horizontal length of the true track."""
        return float(np.hypot(np.diff(self.north_m), np.diff(self.east_m)).sum())


def drift(track: Track) -> DriftScore | None:
    if track.nav_error_m is None or not len(track.nav_error_m):
        return None
    final = float(track.nav_error_m[-1])
    length = track.length_m()
    return DriftScore(max_m=float(track.nav_error_m.max()), final_m=final, distance_m=length,
                      final_pct_of_distance=100.0 * final / length if length > 0 else None)

