"""Targets keep their ids from report to report: a target seen again is the same target,
refined, never a second one. A new box is the known target whose footprint, grown by MATCH_M,
it overlaps most (grown, so that two partial views of one object, a strip of it seen at a
swath's edge and then another, still meet); the rest get the next free ids. Every target
ever given an id stays known, with its latest box: one that drops below significance for an
update (a partial view, then more soundings of the seabed around it) and comes back is still
the same target.

One object can also be seen first as two pieces too far apart to link (a wall at one swath's
edge, the top from the next lane) and so get two ids; when a later box takes in a known
target that no box of its own matched, the two were one, and the younger id is retired into
the older (`merged`), never to come back.
"""

from __future__ import annotations

import math

import shapely

from schemas.report import ReportTarget

MATCH_M = 2.0  # footprints this close are the same object
# A known target is a piece of a box whose footprint, grown by MATCH_M, covers this share of
# the known one's own footprint.
ABSORB_SHARE = 0.5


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
        self.retired: dict[int, int] = {}  # each merged id -> the id of the target it is in now

    def assign(self, targets: list[ReportTarget]) -> list[int]:
        """Give each target (in place) its id; the ids that are new. Pieces of one object
        that had ids of their own are merged (`retired`)."""
        known = list(self.known.values())
        old_fps = [footprint(old).buffer(MATCH_M) for old in known]
        new_fps = [footprint(t).buffer(MATCH_M) for t in targets]
        pairs = []
        for i, fp in enumerate(new_fps):
            for j, old_fp in enumerate(old_fps):
                overlap = fp.intersection(old_fp).area
                if overlap > 0:
                    pairs.append((-overlap, math.dist(targets[i].center, known[j].center), i, j))
        pairs.sort()
        ids: dict[int, int] = {}  # target index -> its id
        taken_old: set[int] = set()
        for _, _, i, j in pairs:
            if i in ids or j in taken_old:
                continue
            ids[i] = known[j].id
            taken_old.add(j)
        # Known targets no box matched that a box now takes in: pieces of that box's object.
        loose = [(j, footprint(known[j])) for j in range(len(known)) if j not in taken_old]
        claimed: set[int] = set()
        for i, fp in enumerate(new_fps):
            pieces = [known[j].id for j, own in loose if known[j].id not in claimed
                      and fp.intersection(own).area >= ABSORB_SHARE * own.area]
            if not pieces:
                continue
            claimed |= set(pieces)
            group = pieces + ([ids[i]] if i in ids else [])
            ids[i] = keep = min(group)
            for k in group:
                if k != keep:
                    del self.known[k]
                    self.retired = {old: keep if to == k else to
                                    for old, to in self.retired.items()}
                    self.retired[k] = keep
        fresh = []
        for i, t in enumerate(targets):
            if i not in ids:
                ids[i] = self.next_id
                self.next_id += 1
                fresh.append(ids[i])
            t.id = ids[i]
            self.known[t.id] = t.model_copy()
        return fresh
