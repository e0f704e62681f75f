"""The planner service as a real process behind a real router: paths for good queries,
reasons for bad ones, several queries at once, and it keeps serving."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from runtime.bus import QueryFailed
from schemas.planning import Obstacle, PlanRequest, Pose, VehicleLimits
from schemas.topics import PLAN
from tests.conftest import start_service, wait_present

pytestmark = pytest.mark.timeout(120)

LIMITS = VehicleLimits(speed_mps=1.5, min_turn_radius_m=15.0, max_vertical_speed_mps=0.3,
                       min_altitude_m=0.0, max_depth_m=300.0)


def request(i: int, goal: Pose, **extra) -> PlanRequest:
    return PlanRequest(request_id=f"q{i}", start=Pose(north_m=0, east_m=0, depth_m=20,
                                                      heading_rad=0.0),
                       goal=goal, limits=LIMITS, budget_s=0.3, seed=i, **extra)


def check(reply, req: PlanRequest) -> None:
    pts = np.asarray(reply.path.points)
    assert reply.request_id == req.request_id
    assert reply.stage in ("rrt_star", "smoothed")
    assert np.linalg.norm(pts[0] - [req.start.north_m, req.start.east_m, req.start.depth_m]) < 0.5
    assert np.linalg.norm(pts[-1] - [req.goal.north_m, req.goal.east_m, req.goal.depth_m]) < 0.5
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert seg.max() <= 1.0 + 1e-9
    assert reply.length_m == pytest.approx(seg.sum(), rel=1e-6)
    assert np.max(np.abs(np.diff(pts[:, 2])) / seg) * 1.5 <= 0.3 + 1e-6
    assert reply.planning_s > 0


async def test_the_planner_answers_refuses_and_plans_concurrently(procs, endpoint, client):
    start_service(procs, endpoint, "services.planner.service:Planner", "--clock", "wall",
                  "--param", "workers=2")
    await wait_present(client, "planner")  # present only once it serves

    goal = Pose(north_m=250, east_m=80, depth_m=45, heading_rad=math.pi / 2)
    req = request(0, goal)
    check(await client.query(PLAN, req, timeout_s=30), req)

    # A wall across the way: the search goes around, the smoother tightens the detour.
    wall = Obstacle(center_m=(120.0, 40.0), size_m=(10.0, 120.0), yaw_rad=0.3,
                    top_depth_m=0.0, bottom_depth_m=200.0)
    req = request(1, goal, obstacles=[wall])
    reply = await client.query(PLAN, req, timeout_s=30)
    check(reply, req)
    assert reply.length_m > 270.0  # longer than the open-water optimum of about 267 m

    # A goal inside an obstacle is refused with the planner's reason; so is an impossible one.
    with pytest.raises(QueryFailed) as err:
        await client.query(PLAN, request(2, Pose(north_m=120, east_m=40, depth_m=50,
                                                 heading_rad=0.0), obstacles=[wall]),
                           timeout_s=30)
    assert err.value.reason == "goal_invalid"
    assert "obstacle" in err.value.detail
    with pytest.raises(QueryFailed) as err:
        await client.query(PLAN, request(3, Pose(north_m=100, east_m=0, depth_m=400,
                                                 heading_rad=0.0)), timeout_s=30)
    assert err.value.reason == "goal_invalid"

    # Several queries in flight at once, all answered, each its own.
    reqs = [request(10 + i, Pose(north_m=150 + 30 * i, east_m=-60 + 20 * i, depth_m=30,
                                 heading_rad=0.3 * i), obstacles=[wall]) for i in range(4)]
    replies = await asyncio.gather(*(client.query(PLAN, r, timeout_s=60) for r in reqs))
    for r, q in zip(replies, reqs, strict=True):
        check(r, q)

    # Still serving after all that.
    req = request(20, goal)
    check(await client.query(PLAN, req, timeout_s=30), req)
