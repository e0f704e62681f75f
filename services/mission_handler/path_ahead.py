"""The path kept ahead of the vehicle: what the follower was sent, where it ends (the tail, the
start of the next plan), how long it lasts, and the hold paths that keep it long enough for
the query in flight: a straight line on from the tail, a long hold cut short, a circle back
to the tail while a plan is late."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from schemas.frontseat import FrontseatEvent
from schemas.mission import MissionSpec, SubareaState
from schemas.nav import NavState
from schemas.planning import FollowPath, Pose, Route
from services.mission_handler.actions import Ids, Now, Outbox, SendPath
from services.mission_handler.follower_watch import FollowerWatch
from services.mission_handler.subareas import densify

HOLD_SLACK_MISSION_S = 20.0  # a hold longer than needed by this much is cut
MIN_HOLD_M = 20.0
EXTEND_MARGIN_MISSION_S = 10.0  # a late query gets a circle when less than this is ahead


@dataclass(frozen=True)
class SentPath:
    """A path handed to the follower, as the handler remembers it."""

    path_id: str
    length_m: float
    kind: str


def handover_pose(ev: FrontseatEvent, depth_m: float) -> Pose | None:
    """Where the handover event says the vehicle was, at `depth_m` (None: it does not say)."""
    if ev.north_m is None or ev.east_m is None or ev.heading_rad is None:
        return None
    return Pose(north_m=ev.north_m, east_m=ev.east_m, depth_m=depth_m,
                heading_rad=ev.heading_rad % (2 * math.pi))


class PathAhead:
    def __init__(self, spec: MissionSpec, follower: FollowerWatch, ids: Ids, out: Outbox,
                 log: Any) -> None:
        self.spec = spec
        self.follower = follower
        self.ids = ids
        self.out = out
        self.log = log
        self.tail: Pose | None = None  # where the last path sent ends, heading as it heads
        self.sent: list[SentPath] = []  # since the last replacement
        self.last_points: np.ndarray | None = None  # of the last path sent
        self.sent_t_s: float | None = None  # mission time the last path was sent...
        self.sent_wall_s = 0.0  # ...and its wall time

    def sent_ids(self) -> list[str]:
        return [s.path_id for s in self.sent]

    def send(self, path: Route, kind: str, sub: SubareaState | None, now: Now,
             mode: str = "append", planning_s: float = 0.0) -> str:
        """To the follower, after what it has (or instead, `mode="replace"`); its id."""
        self.out.put(SendPath(FollowPath(
            t_s=now.t_s, path=path, mode=mode, label=sub.label if sub else "hold", kind=kind,
            ref_id=sub.ref_id if sub else None, planning_s=planning_s)))
        if mode == "replace":
            self.sent.clear()
        self.sent.append(SentPath(path.path_id, path.length_m, kind))
        self.last_points = path.points
        self.sent_t_s = now.t_s
        self.sent_wall_s = now.wall_s
        end, prev = path.points[-1], path.points[-2]
        self.tail = Pose(north_m=float(end[0]), east_m=float(end[1]), depth_m=float(end[2]),
                         heading_rad=math.atan2(end[1] - prev[1], end[0] - prev[0]) % (2 * math.pi))
        return path.path_id

    def ahead_s(self) -> float:
        """Mission seconds of path the follower has before it runs dry."""
        ids = self.sent_ids()
        f = self.follower
        if f.path_id in ids:
            i = ids.index(f.path_id)
            metres = (self.sent[i].length_m - f.along_m
                      + sum(s.length_m for s in self.sent[i + 1:]))
        else:
            metres = sum(s.length_m for s in self.sent if s.path_id not in f.done)
        return metres / self.spec.vehicle.speed

    def hold(self, mission_s: float, now: Now, mode: str = "append") -> None:
        """A straight path on from the tail, at its depth, `mission_s` long (20 m at least)."""
        t = self.tail
        assert t is not None
        length = max(self.spec.vehicle.speed * mission_s, MIN_HOLD_M)
        a = (t.north_m, t.east_m, t.depth_m)
        b = (t.north_m + length * math.cos(t.heading_rad),
             t.east_m + length * math.sin(t.heading_rad), t.depth_m)
        path = Route(path_id=self.ids.next("hold", "line"), points=densify(a, b, 2.0),
                     speed_mps=self.spec.vehicle.speed)
        self.send(path, "hold", None, now, mode=mode)
        self.log.info("hold", length_m=round(length, 1), mode=mode)

    def first_hold(self, handover: Pose | None, nav: NavState | None, depth_m: float,
                   mission_s: float, now: Now) -> bool:
        """Control kept at once: straight on at `depth_m`, from where the frontseat says the
        vehicle was at the handover (the same at any speed), else from the navigation; False
        while there is neither."""
        if handover is not None:
            self.tail = handover
        elif nav is not None:
            self.tail = Pose(north_m=nav.north_m, east_m=nav.east_m, depth_m=depth_m,
                             heading_rad=nav.heading_rad)
        else:
            return False
        self.hold(mission_s, now, mode="replace")
        return True

    def restart_from(self, nav: NavState, need_s: float, now: Now) -> None:
        """Replace whatever the follower has with a hold from where the vehicle is."""
        self.tail = Pose(north_m=nav.north_m, east_m=nav.east_m, depth_m=nav.depth_m,
                         heading_rad=nav.heading_rad)
        self.hold(need_s, now, mode="replace")

    def keep_ahead(self, need_s: float, now: Now) -> None:
        """Before a query, make the path ahead last about `need_s`, what the query may take:
        extend the tail straight on when it is shorter, and when the vehicle is on a hold
        path that runs on far longer, cut it there, so the plan starts where the vehicle will
        be when it comes and not at the far end of the hold."""
        if self.tail is None:
            return
        ahead_s = self.ahead_s()
        if ahead_s < need_s:
            self.hold(need_s - ahead_s, now)
            return
        last = self.sent[-1]
        if last.kind == "hold" and self.follower.path_id == last.path_id \
                and ahead_s > need_s + HOLD_SLACK_MISSION_S:
            self._cut(last, need_s, now)

    def _cut(self, last: SentPath, need_s: float, now: Now) -> None:
        along = self.follower.along_m
        points = self.last_points
        assert points is not None
        keep = np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1).cumsum()
        cut = int(np.searchsorted(keep, along + need_s * self.spec.vehicle.speed)) + 1
        first = int(np.searchsorted(keep, max(along - 2.0, 0.0)))
        if cut - first >= 2:
            short = Route(path_id=self.ids.next("hold", "line"), points=points[first:cut + 1],
                          speed_mps=self.spec.vehicle.speed)
            self.send(short, "hold", None, now, mode="replace")
            self.log.info("hold_cut", length_m=round(short.length_m, 1),
                          was_m=round(last.length_m, 1))

    def extend(self, waited_wall_s: float, expected_wall_s: float, now: Now) -> None:
        """A query has taken `waited_wall_s` of the `expected_wall_s` it should, and the path
        ahead runs short: add a circle that starts and ends at the tail, heading as it heads,
        so that the plan asked from there still starts where the path ends."""
        if self.tail is None:
            return
        if waited_wall_s < 0.9 * expected_wall_s:
            return  # not late yet: the path ahead was sized for it
        if self.ahead_s() >= expected_wall_s * now.compute_speed + EXTEND_MARGIN_MISSION_S:
            return
        t = self.tail
        r = 2.0 * self.spec.vehicle.min_turn_radius
        cn, ce = t.north_m - r * math.sin(t.heading_rad), t.east_m + r * math.cos(t.heading_rad)
        start = math.atan2(t.east_m - ce, t.north_m - cn)
        turn = np.linspace(0.0, 2 * math.pi, max(int(2 * math.pi * r), 16) + 1)
        points = np.column_stack([cn + r * np.cos(start + turn), ce + r * np.sin(start + turn),
                                  np.full(turn.size, t.depth_m)])
        points[-1] = (t.north_m, t.east_m, t.depth_m)
        circle = Route(path_id=self.ids.next("hold", "circle"), points=points,
                       speed_mps=self.spec.vehicle.speed)
        self.send(circle, "hold", None, now)
        self.tail = t  # round and back: the tail is where it was, as it was
        self.log.info("hold_extended", circle_m=round(circle.length_m, 1),
                      waited_s=round(waited_wall_s, 2), ahead_s=round(self.ahead_s(), 1))
