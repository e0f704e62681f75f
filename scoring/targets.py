"""Which true targets the report found: each true target matched to at most one reported
target within the target's size plus the navigation's error when that report was made (the
report is in the navigation frame); every report left over is a false detection.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from schemas.report import ReportTarget
from schemas.scenario import BoxTarget, Target
from schemas.score import FalseDetection, HeightRecall
from scoring.tracks import Track

# Recall is told by these height bands, m (the last one open): the detector's significance
# test is hardest on the low ones.
HEIGHT_BANDS_M = (0.0, 1.0, 2.0, 3.0, 5.0)
_NO_MATCH = 1e6  # the cost of an impossible pair: above any sum of possible ones (each <= 1)


def size_m(target: Target) -> float:
    """How far from its centre a report of it may lie: half its longer side, or its radius."""
    if isinstance(target, BoxTarget):
        return max(target.size[0], target.size[1]) / 2.0
    return target.radius


def height_m(target: Target) -> float:
    return target.size[2] if isinstance(target, BoxTarget) else target.height


@dataclass(frozen=True)
class Match:
    report: int  # index into the report's targets
    distance_m: float
    radius_m: float
    nav_error_m: float


def match(truth: list[Target], reported: list[ReportTarget],
          track: Track) -> tuple[dict[int, Match], list[FalseDetection]]:
    """The matches by true target index, and the false detections. As many true targets as
    possible are matched (an optimal assignment), and among such, the closest reports."""
    if not truth or not reported:
        return {}, [_false(r, truth, None) for r in reported]
    centres = np.asarray([t.center for t in truth], dtype=float)
    seen = np.asarray([r.center for r in reported], dtype=float)
    dist = np.hypot(centres[:, None, 0] - seen[None, :, 0], centres[:, None, 1] - seen[None, :, 1])
    errors = np.asarray([track.nav_error_at(r.found_t) for r in reported])
    radius = np.asarray([size_m(t) for t in truth])[:, None] + errors[None, :]
    ok = dist <= radius
    cost = np.where(ok, dist / np.maximum(radius, 1e-9), _NO_MATCH)
    rows, cols = linear_sum_assignment(cost)
    matches = {int(i): Match(int(j), float(dist[i, j]), float(radius[i, j]), float(errors[j]))
               for i, j in zip(rows, cols, strict=True) if ok[i, j]}
    taken = {m.report for m in matches.values()}
    false = []
    for j, r in enumerate(reported):
        if j in taken:
            continue
        near = np.flatnonzero(ok[:, j])
        # Near a true target another report got: the closest such one, a duplicate of it.
        dup = int(near[np.argmin(dist[near, j])]) if near.size else None
        false.append(_false(r, truth, dup, float(dist[:, j].min())))
    return matches, false


def _false(r: ReportTarget, truth: list[Target], duplicate_of: int | None,
           nearest_m: float | None = None) -> FalseDetection:
    if nearest_m is None and truth:
        nearest_m = min(math.dist(r.center, t.center) for t in truth)
    return FalseDetection(report_id=r.id, center=r.center, nearest_true_m=nearest_m,
                          duplicate_of=duplicate_of)


def recall_by_height(heights_m: list[float], found: list[bool]) -> list[HeightRecall]:
    out = []
    edges = [*HEIGHT_BANDS_M, None]
    for lo, hi in itertools.pairwise(edges):
        inside = [f for h, f in zip(heights_m, found, strict=True)
                  if h >= lo and (hi is None or h < hi)]
        out.append(HeightRecall(min_height_m=lo, max_height_m=hi, targets=len(inside),
                                found=sum(inside),
                                recall=sum(inside) / len(inside) if inside else None))
    return out
