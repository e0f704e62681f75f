"""The path follower as a service: paths in, setpoints out, progress published.

It flies the current path with integral LOS guidance at a steady rate in mission time;
`replace` swaps the current path (and drops the queue), `append` queues one after it. With
nothing to fly it stays silent: the frontseat's setpoint timeout then takes over, by design.
"""

from __future__ import annotations

from pydantic import Field

from runtime.service import Latest, Service
from runtime.tasks import run_with_daemons
from schemas.base import Model
from schemas.nav import NavState
from schemas.topics import FOLLOW_PATH, NAV, PATH_PROGRESS, SETPOINT
from services.path_follower.los import LosParams
from services.path_follower.queue import PathQueue


class FollowerParams(Model):
    rate_hz: float = Field(5.0, gt=0, le=50, description="setpoints per mission second")
    lookahead_m: float = Field(25.0, gt=0)
    integral_gain: float = Field(0.3, ge=0)
    acceptance_m: float = Field(5.0, gt=0)


class PathFollower(Service):
    name = "follower"
    Params = FollowerParams
    reads = (NAV, FOLLOW_PATH)
    writes = (SETPOINT, PATH_PROGRESS)

    async def run(self) -> None:
        p = self.params
        self.paths = PathQueue(LosParams(lookahead_m=p.lookahead_m,
                                         integral_gain=p.integral_gain,
                                         acceptance_m=p.acceptance_m), self.log)
        nav = self.ctx.latest(NAV)
        commands = self.ctx.subscribe(FOLLOW_PATH)
        self.ctx.ready()
        await run_with_daemons(self._guide(nav), commands.feed(self.paths.receive))

    async def _guide(self, navs: Latest[NavState]) -> None:
        setpoints = self.ctx.publisher(SETPOINT)
        progress = self.ctx.publisher(PATH_PROGRESS)
        async for t in self.ctx.clock.every(1.0 / self.params.rate_hz):
            step = self.paths.step(t, navs.value, self.ctx.name)
            if step.setpoint is not None:
                setpoints.put(step.setpoint)
            if step.progress is not None:
                progress.put(step.progress)
