"""Each true target's inspection in truth: how close, horizontally, the true track came to
the true centre while at the target's clearance depth. The track is taken as straight between
its rows (about 1.5 m apart), so a pass between two rows is not missed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scoring.tracks import Track

DEPTH_BAND_M = 2.0  # the track is at clearance depth within this much, up or down
INSPECTED_WITHIN_M = 2.0  # horizontally from the true centre, to count as inspected


@dataclass(frozen=True)
class Pass:
    distance_m: float | None  # None: the track was never in the depth band
    depth_error_m: float | None  # depth there minus the clearance depth (+: deeper)
    t_s: float | None

    @property
    def inspected(self) -> bool:
        return self.distance_m is not None and self.distance_m <= INSPECTED_WITHIN_M


def closest_pass(track: Track, north_m: float, east_m: float, clearance_depth_m: float,
                 band_m: float = DEPTH_BAND_M) -> Pass:
    t, n, e, d = track.t_s, track.north_m, track.east_m, track.depth_m
    if len(t) == 0:
        return Pass(None, None, None)
    if len(t) == 1:  # a single row is a segment of no length
        t, n, e, d = (np.repeat(x, 2) for x in (t, n, e, d))
    d0, dd = d[:-1], np.diff(d)
    lo, hi = clearance_depth_m - band_m, clearance_depth_m + band_m
    # Where along each segment (0..1) the depth is inside the band: it is linear in between.
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = (lo - d0) / dd, (hi - d0) / dd
    level = dd == 0.0
    s0 = np.where(level, 0.0, np.clip(np.minimum(a, b), 0.0, 1.0))
    s1 = np.where(level, 1.0, np.clip(np.maximum(a, b), 0.0, 1.0))
    inside = np.where(level, (d0 >= lo) & (d0 <= hi), s0 <= s1)
    # A level segment outside the band, or a sloping one that only touches it at an end
    # outside [0, 1], has no part in it.
    inside &= ~(~level & ((np.maximum(a, b) < 0.0) | (np.minimum(a, b) > 1.0)))
    if not inside.any():
        return Pass(None, None, None)
    k = np.flatnonzero(inside)
    pn, pe = n[k], e[k]
    vn, ve = n[k + 1] - pn, e[k + 1] - pe
    v2 = vn * vn + ve * ve
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(v2 > 0, ((north_m - pn) * vn + (east_m - pe) * ve) / v2, 0.0)
    s = np.clip(s, s0[k], s1[k])
    dist = np.hypot(pn + s * vn - north_m, pe + s * ve - east_m)
    best = int(np.argmin(dist))
    j = k[best]
    depth = d[j] + s[best] * (d[j + 1] - d[j])
    when = t[j] + s[best] * (t[j + 1] - t[j])
    return Pass(float(dist[best]), float(depth - clearance_depth_m), float(when))
