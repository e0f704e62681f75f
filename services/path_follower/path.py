"""A path as the follower sees it: a dense polyline with arc length, projection and lookup.

Projection searches forward from the last known position along the path, within a window,
so that a path that comes back near itself (a U-turn, a loop) is never short-cut.
"""

from __future__ import annotations

import math

import numpy as np


class Polyline:
    """Points (M, 3) [north, east, depth] with their cumulative arc length in the plane."""

    def __init__(self, points: np.ndarray) -> None:
        pts = np.asarray(points, dtype=float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1) > 1e-6])
        self.points = pts[keep]
        if len(self.points) < 2:
            raise ValueError("a path needs two distinct points")
        seg = np.diff(self.points[:, :2], axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)
        self.seg_dir = seg / self.seg_len[:, None]
        self.s = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.length = float(self.s[-1])

    def at(self, s: float) -> np.ndarray:
        """The point [n, e, depth] at arc length s (clamped to the path)."""
        s = min(max(s, 0.0), self.length)
        i = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.seg_len) - 1))
        f = (s - self.s[i]) / self.seg_len[i]
        return self.points[i] + f * (self.points[i + 1] - self.points[i])

    def bearing(self, s0: float, s1: float) -> float:
        """Bearing (rad, clockwise from north) of the chord from s0 to s1."""
        a, b = self.at(s0), self.at(s1)
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-6:
            i = int(np.clip(np.searchsorted(self.s, s0, side="right") - 1, 0,
                            len(self.seg_len) - 1))
            return math.atan2(self.seg_dir[i, 1], self.seg_dir[i, 0])
        return math.atan2(b[1] - a[1], b[0] - a[0])

    def project(self, north: float, east: float, s_hint: float,
                window_m: float) -> tuple[float, float]:
        """(arc length, signed cross-track distance, + to starboard) of the nearest point on
        the path within [s_hint - window/4, s_hint + window]."""
        lo = np.searchsorted(self.s, s_hint - window_m / 4, side="right") - 1
        hi = np.searchsorted(self.s, s_hint + window_m, side="left")
        lo, hi = max(int(lo), 0), min(max(int(hi), int(lo) + 1), len(self.seg_len))
        a = self.points[lo:hi, :2]
        d = self.seg_dir[lo:hi]
        rel = np.array([north, east]) - a
        t = np.clip(np.einsum("ij,ij->i", rel, d), 0.0, self.seg_len[lo:hi])
        foot = a + t[:, None] * d
        dist = np.linalg.norm(np.array([north, east]) - foot, axis=1)
        k = int(np.argmin(dist))
        cross = -rel[k, 0] * d[k, 1] + rel[k, 1] * d[k, 0]
        return float(self.s[lo + k] + t[k]), float(cross)
