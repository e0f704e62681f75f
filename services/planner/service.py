"""The planner as a service: answers the PLAN query with `plan()`, each solve in a worker
process (planning is CPU-bound), several queries in flight; a query the planner cannot answer
gets a RefuseQuery with the planner's reason, never a crash. The runtime holds the compute
lease while a query is handled.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from runtime.bus import RefuseQuery
from runtime.service import Service
from schemas.base import Model
from schemas.planning import PlanReply, PlanRequest, Route
from schemas.topics import PLAN
from services.planner import PlanError, plan


class PlannerParams(Model):
    workers: int = Field(1, ge=1, le=32, description="worker processes, one plan each at once")
    queue: int = Field(4, ge=1, le=256, description="queries accepted beyond the busy workers")
    margin_m: float = Field(1.0, ge=0, description="kept from obstacles, on top of their size")
    smooth: bool = True
    smooth_time_s: float = Field(
        2.0, gt=0, description="wall s the smoothing may take per plan, building and solving")
    first_delay_s: float = Field(
        0.0, ge=0, le=600, description="wall s the first plan takes on top: a slow planner, "
        "for drills and tests of the handler's holds")


@dataclass(frozen=True)
class Solved:
    """What a worker sends back of a plan: the path and how it was made."""

    points: np.ndarray  # (M, 3) [north, east, depth] m
    stage: str
    length_m: float
    note: str


def solve(request: PlanRequest, margin_m: float, smooth: bool, smooth_time_s: float) -> Solved:
    """One plan, in a worker process. Raises PlanError (which crosses the process as itself)
    when the planner cannot answer."""
    def pose(p) -> tuple[float, float, float, float]:
        return (p.north_m, p.east_m, p.depth_m, math.degrees(p.heading_rad))

    lim = request.limits
    result = plan(pose(request.start), pose(request.goal), lim.speed_mps,
                  lim.min_turn_radius_m, lim.max_vertical_speed_mps, request.budget_s,
                  request.seed, seabed=request.bathymetry, obstacles=request.obstacles,
                  min_altitude=lim.min_altitude_m, max_depth=lim.max_depth_m,
                  area=request.area_m, smooth=smooth, margin=margin_m,
                  smooth_time_s=smooth_time_s)
    return Solved(result.path, result.stage, result.length, result.note)


def warm_up() -> None:
    """Load IPOPT in the worker, so that the first real query does not pay for it."""
    plan((0.0, 0.0, 10.0, 0.0), (60.0, 0.0, 10.0, 0.0), budget_s=0.05)
    plan((0.0, 0.0, 10.0, 0.0), (60.0, 0.0, 10.0, 90.0), budget_s=0.05,
         area=[(-30.0, -20.0), (90.0, -20.0), (90.0, 5.0), (-30.0, 5.0)])


class Planner(Service):
    """Serves PLAN: start-to-goal paths the vehicle can fly."""

    name = "planner"
    Params = PlannerParams
    writes = (PLAN,)

    async def run(self) -> None:
        p = self.params
        queries = self.ctx.queryable(PLAN)
        answered = failed = 0

        async def handle(request: PlanRequest) -> PlanReply:
            nonlocal answered, failed
            started = time.perf_counter()
            try:
                if p.first_delay_s and answered + failed == 0:
                    await asyncio.sleep(p.first_delay_s)  # wall: it stands for computing
                out = await pool.run(solve, request, p.margin_m, p.smooth, p.smooth_time_s)
            except PlanError as exc:
                failed += 1
                self.ctx.detail = f"{answered} planned, {failed} refused"
                self.log.info("plan_refused", request_id=request.request_id,
                              reason=exc.reason, detail=exc.message[:200])
                raise RefuseQuery(exc.reason, exc.message[:500]) from None
            planning_s = time.perf_counter() - started
            answered += 1
            self.ctx.detail = f"{answered} planned, {failed} refused"
            self.log.info("planned", request_id=request.request_id, stage=out.stage,
                          length_m=round(out.length_m, 1), planning_s=round(planning_s, 3))
            path = Route(path_id=request.request_id, points=out.points,
                         speed_mps=request.limits.speed_mps)
            return PlanReply(request_id=request.request_id, path=path, stage=out.stage,
                             planning_s=planning_s, length_m=out.length_m,
                             note=out.note[:500])

        # Ready once warm: the mission starts only then, so the warm-up takes no CPU from it
        # and the first query does not wait behind it.
        async with self.ctx.worker_pool(p.workers, warm_up=warm_up) as pool:
            await pool.warmed()
            self.ctx.ready()
            await queries.serve(handle, concurrency=p.workers + p.queue)
