"""The path follower as a service: paths in, setpoints out, progress published.

It answers every navigation fix with a setpoint (integral LOS along the current path, the
heading crabbed against the water's current as the velocity over ground shows it), and
each setpoint says which fix it answers, so that a simulated frontseat can keep in lockstep
with it. `replace` swaps the current path (and drops the queue), `append` queues one after
it. While the frontseat gives it control and it has nothing to fly, it holds a circle of its
own; without control it sends nothing.
"""

from __future__ import annotations

import os
import time
from typing import Any

from pydantic import Field

from runtime.service import Service
from runtime.tasks import run_with_daemons
from schemas.base import Model
from schemas.frontseat import BACKSEAT_STEERS, FrontseatStatus, Mode
from schemas.mission import MissionSetup
from schemas.nav import NavState
from schemas.topics import FOLLOW_PATH, FRONTSEAT_STATUS, NAV, PATH_PROGRESS, SETPOINT
from services.path_follower.hold import HoldParams
from services.path_follower.los import LosParams
from services.path_follower.queue import PathQueue

# This close to the end of what it was given (mission s at the path's speed), the backseat is
# about to decide what comes next, or that the mission is done: the follower holds the compute
# lease (a simulated clock then runs at the computer's speed), in step with the navigation it
# answers, so at the same mission time at any speed. The handler's word would come a hop
# later, which at speed max is seconds of mission. It is the follower's own hold: no query
# and no worker job, which the runtime holds the lease for, is under way then.
DECIDING_AHEAD_MISSION_S = 8.0


class FollowerParams(Model):
    lookahead_m: float = Field(25.0, gt=0)
    integral_gain: float = Field(0.3, ge=0)
    acceptance_m: float = Field(5.0, gt=0)
    hold_radius_m: float = Field(30.0, gt=0, description="the own hold's circle")
    min_altitude_m: float = Field(5.0, ge=0, description="the own hold keeps above this")
    max_depth_m: float = Field(100.0, gt=0)
    speed_mps: float | None = Field(None, gt=0, description="the own hold's; None: as now")


class PathFollower(Service):
    name = "follower"
    Params = FollowerParams
    reads = (NAV, FOLLOW_PATH, FRONTSEAT_STATUS)
    writes = (SETPOINT, PATH_PROGRESS)

    @classmethod
    def mission_params(cls, setup: MissionSetup) -> dict[str, Any]:
        v = setup.spec.vehicle
        return {"hold_radius_m": 2.0 * v.min_turn_radius, "min_altitude_m": v.min_altitude,
                "max_depth_m": v.max_depth, "speed_mps": v.speed}

    async def run(self) -> None:
        p = self.params
        self.paths = PathQueue(
            LosParams(lookahead_m=p.lookahead_m, integral_gain=p.integral_gain,
                      acceptance_m=p.acceptance_m), self.log,
            HoldParams(radius_m=p.hold_radius_m, min_altitude_m=p.min_altitude_m,
                       max_depth_m=p.max_depth_m),
            epoch=f"{os.getpid()}.{time.monotonic_ns()}")  # a restart is a new queue
        self.nav: NavState | None = None
        self.mode: Mode | None = None
        self.requested = False  # the frontseat's word: control asked for, not yet taken
        self.setpoints = self.ctx.publisher(SETPOINT)
        self.progress = self.ctx.publisher(PATH_PROGRESS)
        navs = self.ctx.subscribe(NAV)
        commands = self.ctx.subscribe(FOLLOW_PATH)
        status = self.ctx.subscribe(FRONTSEAT_STATUS)
        self.ctx.ready()
        await run_with_daemons(navs.feed(self._on_nav), commands.feed(self.paths.receive),
                               status.feed(self._on_status))

    def _on_nav(self, nav: NavState) -> None:
        self.nav = nav
        self._answer(nav)

    def _on_status(self, status: FrontseatStatus) -> None:
        was = self._steers()
        self.mode, self.requested = status.mode, status.control_requested
        if self._steers() and not was and self.nav is not None:
            self._answer(self.nav)  # given control (or asked to take it): answer now

    def _steers(self) -> bool | None:
        """Whether to send setpoints: in control, or in the idle circle when the backseat has
        asked for control back and there is a path to fly (its first setpoint takes control;
        the own hold never does)."""
        if self.mode is None:
            return None
        if self.mode is Mode.LOITER and self.requested:
            return self.paths.current() is not None
        return self.mode in BACKSEAT_STEERS

    def _answer(self, nav: NavState) -> None:
        in_control = self._steers()
        step = self.paths.step(nav.t_s, nav, self.ctx.name, in_control, self.params.speed_mps)
        speed = self.params.speed_mps or max(nav.surge_mps, 0.1)
        self.ctx.computing.hold("deciding", bool(in_control) and
                                self.paths.ahead_m() < DECIDING_AHEAD_MISSION_S * speed)
        if step.setpoint is not None:
            self.setpoints.put(step.setpoint)
        if step.progress is not None:
            self.progress.put(step.progress)
