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

from schemas.detection import DetectedTarget
from services.detector.targets import TargetBox

MATCH_M = 2.0  # footprints this close are the same object
# A known target is a piece of a box whose footprint, grown by MATCH_M, covers this share of
# the known one's own footprint.
ABSORB_SHARE = 0.5


def footprint(center_m: tuple[float, float], length_m: float, width_m: float,
              yaw_rad: float) -> shapely.Polygon:
    """An oriented box in plan view, [north, east]."""
    length, width = max(length_m, 0.1), max(width_m, 0.1)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    corners = [(center_m[0] + a * c * length / 2 - b * s * width / 2,
                center_m[1] + a * s * length / 2 + b * c * width / 2)
               for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    return shapely.Polygon(corners)


def target_footprint(t: DetectedTarget) -> shapely.Polygon:
    return footprint(t.center_m, t.size_m[0], t.size_m[1], t.yaw_rad)


def box_footprint(box: TargetBox) -> shapely.Polygon:
    return footprint(box.center_ne_m, box.length_m, box.width_m, box.yaw_rad)


def target(box: TargetBox, target_id: int) -> DetectedTarget:
    """A box found, as the target of that id."""
    return DetectedTarget(id=target_id, center_m=box.center_ne_m,
                          size_m=(box.length_m, box.width_m, box.height_m),
                          yaw_rad=box.yaw_rad, top_depth_m=box.top_depth_m, points=box.points)


class Identities:
    """The ids given so far, each with its target's latest box, to match new boxes against."""

    def __init__(self) -> None:
        self.known: dict[int, DetectedTarget] = {}
        self.next_id = 0
        self.retired: dict[int, int] = {}  # each merged id -> the id of the target it is in now

    def assign(self, boxes: list[TargetBox]) -> tuple[list[DetectedTarget], list[int]]:
        """The boxes as targets, each with its id; and the ids that are new. Pieces of one
        object that had ids of their own are merged (`retired`)."""
        known = list(self.known.values())
        old_fps = [target_footprint(old).buffer(MATCH_M) for old in known]
        new_fps = [box_footprint(box).buffer(MATCH_M) for box in boxes]
        pairs = []
        for i, fp in enumerate(new_fps):
            for j, old_fp in enumerate(old_fps):
                overlap = fp.intersection(old_fp).area
                if overlap > 0:
                    apart = math.dist(boxes[i].center_ne_m, known[j].center_m)
                    pairs.append((-overlap, apart, i, j))
        pairs.sort()
        ids: dict[int, int] = {}  # target index -> its id
        taken_old: set[int] = set()
        for _, _, i, j in pairs:
            if i in ids or j in taken_old:
                continue
            ids[i] = known[j].id
            taken_old.add(j)
        # Known targets no box matched that a box now takes in: pieces of that box's object.
        loose = [(j, target_footprint(known[j])) for j in range(len(known)) if j not in taken_old]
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
        fresh, targets = [], []
        for i, box in enumerate(boxes):
            if i not in ids:
                ids[i] = self.next_id
                self.next_id += 1
                fresh.append(ids[i])
            targets.append(target(box, ids[i]))
            self.known[ids[i]] = targets[-1]
        return targets, fresh
