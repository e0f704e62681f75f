"""The path follower as a service: paths in, setpoints out, progress published.

It flies the current path with integral LOS guidance at a steady rate in mission time;
`replace` swaps the current path (and drops the queue), `append` queues one after it. With
nothing to fly it stays silent: the frontseat's setpoint timeout then takes over, by design.
"""

from __future__ import annotations

import asyncio
from collections import deque

from pydantic import Field

from runtime.service import Service
from schemas.base import Model
from schemas.nav import NavState, Setpoint
from schemas.planning import FollowPath, PathProgress
from schemas.topics import FOLLOW_PATH, NAV, PATH_PROGRESS, SETPOINT
from services.path_follower.los import IntegralLos, LosParams
from services.path_follower.path import Polyline

PROGRESS_PERIOD_S = 1.0  # mission time
NAV_STALE_S = 2.0  # no setpoint from a navigation fix older than this (mission time)


class FollowerParams(Model):
    rate_hz: float = Field(5.0, gt=0, le=50, description="setpoints per mission second")
    lookahead_m: float = Field(25.0, gt=0)
    integral_gain: float = Field(0.3, ge=0)
    acceptance_m: float = Field(5.0, gt=0)


class Active:
    """The path being flown and its guidance."""

    def __init__(self, cmd: FollowPath, params: LosParams) -> None:
        self.cmd = cmd
        self.los = IntegralLos(Polyline(cmd.path.points), params)


class PathFollower(Service):
    name = "follower"
    Params = FollowerParams
    reads = (NAV, FOLLOW_PATH)
    writes = (SETPOINT, PATH_PROGRESS)

    async def run(self) -> None:
        p = self.params
        self.los_params = LosParams(lookahead_m=p.lookahead_m, integral_gain=p.integral_gain,
                                    acceptance_m=p.acceptance_m)
        self.nav: NavState | None = None
        self.active: Active | None = None
        self.queue: deque[FollowPath] = deque()
        self.done: list[str] = []
        self.cross_track_m = 0.0
        async with asyncio.TaskGroup() as tg:
            tasks = [tg.create_task(self._read_nav()), tg.create_task(self._read_paths())]
            try:
                await self._guide()
            finally:
                for t in tasks:
                    t.cancel()

    async def _read_nav(self) -> None:
        async for nav in self.ctx.subscribe(NAV):
            self.nav = nav

    async def _read_paths(self) -> None:
        async for cmd in self.ctx.subscribe(FOLLOW_PATH):
            if len(cmd.path.points) < 2:
                continue
            if cmd.mode == "replace":
                if self.active is not None:
                    self.log.info("path_replaced", old=self.active.cmd.path.path_id,
                                  new=cmd.path.path_id, dropped=len(self.queue))
                self.queue.clear()
                self.active = None
            self.queue.append(cmd)
            self.log.info("path_received", path_id=cmd.path.path_id, mode=cmd.mode,
                          label=cmd.label, length_m=round(cmd.path.length_m, 1),
                          queued=len(self.queue))

    def _next_path(self) -> None:
        while self.active is None and self.queue:
            cmd = self.queue.popleft()
            try:
                self.active = Active(cmd, self.los_params)
            except ValueError as exc:  # a degenerate path: nothing to fly
                self.log.warning("path_refused", path_id=cmd.path.path_id, error=str(exc))
                self.done.append(cmd.path.path_id)

    async def _guide(self) -> None:
        clock = self.ctx.clock
        setpoints = self.ctx.publisher(SETPOINT)
        progress = self.ctx.publisher(PATH_PROGRESS)
        next_progress = 0.0
        idle_logged = False
        async for t in clock.every(1.0 / self.params.rate_hz):
            self._next_path()
            nav = self.nav
            changed = False
            if self.active is not None and nav is not None and t - nav.t_s <= NAV_STALE_S:
                idle_logged = False
                g = self.active.los.update(nav.t_s, nav.north_m, nav.east_m)
                self.cross_track_m = g.cross_track_m
                setpoints.put(Setpoint(t_s=t, heading_rad=g.heading_rad, depth_m=g.depth_m,
                                       surge_mps=self.active.cmd.path.speed_mps,
                                       source=self.ctx.name))
                if g.done:
                    path_id = self.active.cmd.path.path_id
                    self.done.append(path_id)
                    self.log.info("path_done", path_id=path_id, label=self.active.cmd.label)
                    self.active = None
                    changed = True
                    self._next_path()
            elif self.active is None and not idle_logged and self.done:
                self.log.info("follower_idle", paths_done=len(self.done))
                idle_logged = True
            if changed or t >= next_progress:
                progress.put(self._progress(t))
                next_progress = t + PROGRESS_PERIOD_S

    def _progress(self, t: float) -> PathProgress:
        a = self.active
        return PathProgress(
            t_s=t,
            path_id=a.cmd.path.path_id if a else None,
            along_m=a.los.along_m if a else 0.0,
            length_m=a.los.path.length if a else 0.0,
            cross_track_m=self.cross_track_m if a else 0.0,
            queued=len(self.queue),
            done=self.done[-50:],
        )
