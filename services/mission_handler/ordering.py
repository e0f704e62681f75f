"""The order to fly the subareas in: targets first, then gaps, keeping transits short.

Within each group, a greedy nearest-next tour from where the vehicle is, choosing for each
subarea the end to enter by, then 2-opt moves while they shorten it. Distances are straight
lines in the plane plus the depth change at the vehicle's climb slope, which is what a
transit costs when turns are cheap against the distances.
"""

from __future__ import annotations

import math

from services.mission_handler.subareas import Point3, Subarea


def hop_m(a: Point3, b: Point3, climb_slope: float) -> float:
    return max(math.dist(a[:2], b[:2]), abs(b[2] - a[2]) / climb_slope)


def tour_length(start: Point3, tour: list[Subarea], climb_slope: float) -> float:
    total, here = 0.0, start
    for s in tour:
        total += hop_m(here, s.entry, climb_slope)
        here = s.exit
    return total


def _greedy(start: Point3, items: list[Subarea], climb_slope: float) -> list[Subarea]:
    left = list(items)
    tour, here = [], start
    while left:
        best = min(((hop_m(here, c.entry, climb_slope), i, c)
                    for i, s in enumerate(left) for c in (s, s.reversed())),
                   key=lambda x: x[0])
        _, i, chosen = best
        tour.append(chosen)
        here = chosen.exit
        left.pop(i)
    return tour


def _two_opt(start: Point3, tour: list[Subarea], climb_slope: float) -> list[Subarea]:
    best = tour
    best_len = tour_length(start, best, climb_slope)
    improved = True
    while improved:
        improved = False
        for i in range(len(best) - 1):
            for j in range(i + 1, len(best)):
                middle = [s.reversed() for s in reversed(best[i:j + 1])]
                cand = best[:i] + middle + best[j + 1:]
                length = tour_length(start, cand, climb_slope)
                if length < best_len - 1e-6:
                    best, best_len, improved = cand, length, True
    return best


def order(start: Point3, items: list[Subarea], climb_slope: float) -> list[Subarea]:
    """Inspections, then fills, each a short tour; the fills start where the inspections end."""
    out: list[Subarea] = []
    here = start
    for kind in ("inspect", "fill"):
        group = [s for s in items if s.kind == kind]
        if not group:
            continue
        tour = _two_opt(here, _greedy(here, group, climb_slope), climb_slope)
        out += tour
        here = tour[-1].exit
    return out
