"""The follower's decisions: the path being flown, those queued after it, those done, and
each guidance step (a setpoint from fresh navigation, progress now and then).

`replace` drops the current path and the queue, `append` queues one after them; a path too
degenerate to fly is refused and counted done, so that whoever waits for it is not left
waiting. With control and nothing to fly it holds a circle of its own (`hold.py`) rather than
fall silent; without control it sends nothing. Each decision is logged here. Every fresh fix
teaches the current's estimate (current.py), with or without control, across paths; the
paths are flown crabbed against it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import structlog

from schemas.nav import NavState, Setpoint
from schemas.planning import FollowPath, PathProgress
from services.path_follower.current import CurrentEstimate
from services.path_follower.hold import HoldParams, OwnHold
from services.path_follower.los import IntegralLos, LosParams
from services.path_follower.path import Polyline

DONE_SHOWN = 50  # the newest done paths each progress message lists
PROGRESS_PERIOD_MISSION_S = 1.0
NAV_STALE_MISSION_S = 2.0  # no setpoint from a navigation fix older than this


@dataclass(frozen=True)
class GuidanceStep:
    """What one guidance step says: a setpoint, progress, either, both or neither."""

    setpoint: Setpoint | None
    progress: PathProgress | None


class Active:
    """The path being flown and its guidance."""

    def __init__(self, cmd: FollowPath, params: LosParams) -> None:
        self.cmd = cmd
        self.los = IntegralLos(Polyline(cmd.path.points), params)

    @property
    def path_id(self) -> str:
        return self.cmd.path.path_id


class PathQueue:
    def __init__(self, params: LosParams, log: Any = None,
                 hold: HoldParams | None = None, epoch: str = "") -> None:
        self.params = params
        self.epoch = epoch  # said in every progress: this queue's life, one per process
        self.hold_params = hold or HoldParams()
        self.hold: OwnHold | None = None
        self.holds = 0  # own holds started
        self.log = log if log is not None else structlog.get_logger()
        self.active: Active | None = None
        self.waiting: deque[FollowPath] = deque()
        self.done: list[str] = []
        self.water = CurrentEstimate()
        self._idle_said = False
        self._cross_track_m = 0.0
        self._next_progress_s = 0.0

    def step(self, t_s: float, nav: NavState | None, source: str,
             in_control: bool | None = None, surge_mps: float | None = None) -> GuidanceStep:
        """One guidance step at mission time t_s, from the newest navigation. `in_control`:
        whether the frontseat lets the backseat steer now (None: not known, as without a
        frontseat status); `surge_mps`: the speed of an own hold."""
        active = self.current()
        setpoint = None
        changed = False
        fresh = nav is not None and t_s - nav.t_s <= NAV_STALE_MISSION_S
        if fresh:
            assert nav is not None
            self.water.update(nav)
        if in_control is False:
            self.hold = None
        elif active is not None and fresh:
            assert nav is not None
            self.flying()
            surge = nav.surge_mps
            g = active.los.update(nav.t_s, nav.north_m, nav.east_m,
                                  lambda course: self.water.crab_rad(course, surge))
            self._cross_track_m = g.cross_track_m
            setpoint = Setpoint(t_s=t_s, heading_rad=g.heading_rad, depth_m=g.depth_m,
                                surge_mps=active.cmd.path.speed_mps, source=source,
                                nav_t_s=nav.t_s)
            if g.done:
                self.finish()
                changed = True  # said at once: the mission handler waits for it
        elif in_control and fresh:
            assert nav is not None
            setpoint = self._own_hold(t_s, nav, source, surge_mps or nav.surge_mps)
        else:
            self.idle()
        progress = None
        if changed or t_s >= self._next_progress_s:
            progress = self.progress(t_s, self._cross_track_m)
            self._next_progress_s = t_s + PROGRESS_PERIOD_MISSION_S
        return GuidanceStep(setpoint, progress)

    def receive(self, cmd: FollowPath) -> None:
        if len(cmd.path.points) < 2:
            return
        if cmd.mode == "replace":
            if self.active is not None:
                self.log.info("path_replaced", old=self.active.path_id, new=cmd.path.path_id,
                              dropped=len(self.waiting))
            self.waiting.clear()
            self.active = None
        self.waiting.append(cmd)
        self.log.info("path_received", path_id=cmd.path.path_id, mode=cmd.mode,
                      label=cmd.label, length_m=round(cmd.path.length_m, 1),
                      queued=len(self.waiting))

    def current(self) -> Active | None:
        """The path to fly now: the active one, else the next flyable one from the queue."""
        while self.active is None and self.waiting:
            cmd = self.waiting.popleft()
            try:
                self.active = Active(cmd, self.params)
            except ValueError as exc:  # a degenerate path: nothing to fly
                self.log.warning("path_refused", path_id=cmd.path.path_id, error=str(exc))
                self.done.append(cmd.path.path_id)
        return self.active

    def flying(self) -> None:
        """The active path was flown this step: a later idle spell is worth saying again."""
        self._idle_said = False
        if self.hold is not None:
            self.log.info("own_hold_ended", path_id=self.active.path_id if self.active else None)
            self.hold = None

    def _own_hold(self, t_s: float, nav: NavState, source: str, surge_mps: float) -> Setpoint:
        """In control with nothing to fly: circle where the vehicle is, and say so once."""
        if self.hold is None:
            # Nothing flown yet (the handover): straight on first, as the vehicle was going.
            self.hold = OwnHold(nav, self.hold_params, straight=not self.done)
            self.holds += 1
            self.log.warning("own_hold", t_s=round(t_s, 2),
                             reason="queue ran dry" if self.done else "nothing to fly yet",
                             depth_m=round(self.hold.depth_m, 1),
                             center=[round(c, 1) for c in self.hold.center])
        heading, depth = self.hold.command(nav)
        return Setpoint(t_s=t_s, heading_rad=heading, depth_m=depth, surge_mps=surge_mps,
                        source=source, nav_t_s=nav.t_s)

    def finish(self) -> None:
        """The active path is flown to its end; the next one, if any, becomes active."""
        assert self.active is not None
        self.done.append(self.active.path_id)
        self.log.info("path_done", path_id=self.active.path_id, label=self.active.cmd.label)
        self.active = None
        self.current()

    def idle(self) -> None:
        """A step with nothing to fly: said once per idle spell, after the first path done."""
        if self.active is None and not self._idle_said and self.done:
            self.log.info("follower_idle", paths_done=len(self.done))
            self._idle_said = True

    def ahead_m(self) -> float:
        """Metres left to fly: the rest of the active path and every queued one."""
        a = self.active
        left = a.los.path.length - a.los.along_m if a is not None else 0.0
        return max(left, 0.0) + sum(c.path.length_m for c in self.waiting)

    def progress(self, t_s: float, cross_track_m: float) -> PathProgress:
        a = self.active
        return PathProgress(
            t_s=t_s,
            path_id=a.path_id if a else None,
            along_m=a.los.along_m if a else 0.0,
            length_m=a.los.path.length if a else 0.0,
            cross_track_m=cross_track_m if a else 0.0,
            queued=len(self.waiting),
            done=self.done[-DONE_SHOWN:],
            holding=self.hold is not None,
            epoch=self.epoch,
        )
