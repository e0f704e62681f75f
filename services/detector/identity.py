"""Targets keep their ids from report to report: a target seen again is the same target,
refined, never a second one. A new box is the known target whose footprint, grown by MATCH_M,
it overlaps most (grown, so that two partial views of one object, a strip of it seen at a
swath's edge and then another, still meet); the rest get the next free ids. Every target
ever given an id stays known, with its latest box: one that drops below significance for an
update (a partial view, then more soundings of the seabed around it) and comes back is still
the same target.
"""

from __future__ import annotations

import math

import shapely

from schemas.report import ReportTarget

MATCH_M = 2.0  # footprints this close are the same object


def footprint(t: ReportTarget) -> shapely.Polygon:
    """The target's oriented box in plan view, [north, east]."""
    length, width = max(t.size[0], 0.1), max(t.size[1], 0.1)
    c, s = math.cos(math.radians(t.yaw)), math.sin(math.radians(t.yaw))
    corners = [(t.center[0] + a * c * length / 2 - b * s * width / 2,
                t.center[1] + a * s * length / 2 + b * c * width / 2)
               for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    return shapely.Polygon(corners)


class Identities:
    """The ids given so far, each with its target's latest box, to match new boxes against."""

    def __init__(self) -> None:
        self.known: dict[int, ReportTarget] = {}
        self.next_id = 0

    def assign(self, targets: list[ReportTarget]) -> list[int]:
        """Give each target (in place) its id; the ids that are new."""
        known = list(self.known.values())
        pairs = []
        old_fps = [footprint(old).buffer(MATCH_M) for old in known]
        for i, t in enumerate(targets):
            fp = footprint(t).buffer(MATCH_M)
            for j, old in enumerate(known):
                overlap = fp.intersection(old_fps[j]).area
                if overlap > 0:
                    pairs.append((-overlap, math.dist(t.center, old.center), i, j))
        pairs.sort()
        taken_new, taken_old = set(), set()
        for _, _, i, j in pairs:
            if i in taken_new or j in taken_old:
                continue
            targets[i].id = known[j].id
            taken_new.add(i)
            taken_old.add(j)
        fresh = []
        for i, t in enumerate(targets):
            if i not in taken_new:
                t.id = self.next_id
                self.next_id += 1
                fresh.append(t.id)
        for t in targets:
            self.known[t.id] = t.model_copy()
        return fresh
