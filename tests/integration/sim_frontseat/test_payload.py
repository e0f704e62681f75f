"""The payload simulator as a process on a real router, fed navigation by the test as another
frontseat (DUNE's bridge) would: pings at the sonar's rate of navigation time, on our seabed,
and none while the sonar is off or the vehicle is on the surface."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest

from runtime.bus import Bus
from schemas.frontseat import FrontseatStatus, Mode
from schemas.multibeam import MultibeamPing
from schemas.nav import NavState
from schemas.scenario import Scenario
from schemas.topics import FRONTSEAT_STATUS, MULTIBEAM, NAV
from sim_frontseat.payload.world import World
from tests.conftest import start_service, wait_present

pytestmark = pytest.mark.timeout(90)

SCENARIO = Scenario.model_validate({
    "name": "payload", "seed": 4,
    "seabed": {"depth": 30.0, "slope": [0.02, 0.0], "roughness": 0.05},
    "targets": [{"kind": "box", "center": [40.0, 0.0], "size": [6.0, 4.0, 2.0], "yaw": 0.0}],
    "survey": {"area": [[0, -50], [0, 50], [100, 50], [100, -50]], "depth": 8.0,
               "sonar_off": [[20.0, 25.0]]},
    "multibeam": {"rate": 2.0, "noise": 0.0},
})


def status(mode: Mode, t: float) -> FrontseatStatus:
    return FrontseatStatus(t_s=t, mode=mode, mode_since_s=0.0, mission_timeout_s=1000.0)


async def test_pings_follow_the_navigation_it_is_fed(procs, endpoint, client: Bus):
    pings = client.subscribe(MULTIBEAM)
    start_service(procs, endpoint, "payload", "--clock", "wall", "--params",
                  json.dumps({"scenario": SCENARIO.model_dump(mode="json")}), name="payload")
    await wait_present(client, "payload")
    nav, st = client.publisher(NAV), client.publisher(FRONTSEAT_STATUS)
    st.put(status(Mode.SURVEY, 0.0))
    await asyncio.sleep(0.5)  # the newest status is kept for it, but let it arrive first
    for k in range(0, 301):  # 30 s of navigation at 10 Hz, northwards along east = 0
        t = k * 0.1
        if k == 280:
            st.put(status(Mode.SURFACE, t))
            await asyncio.sleep(0.3)
        nav.put(NavState(t_s=t, north_m=1.5 * t, east_m=0.0, depth_m=8.0, altitude_m=None,
                         heading_rad=0.0, surge_mps=1.5, depth_rate_mps=0.0))
        await asyncio.sleep(0.01)
    got: list[MultibeamPing] = []
    while True:
        try:
            got.append(await pings.next(timeout_s=3.0))
        except TimeoutError:
            break
    times = np.array([p.t_s for p in got])
    # At the sonar's rate of navigation time (the first fix at or after each half second: a
    # latest-only feed may skip a fix on a busy host), never in the sonar-off window or on
    # the surface.
    slots = np.floor(times / 0.5 + 1e-6)
    assert np.all(np.diff(slots) >= 1) and np.all(times - slots * 0.5 < 0.45)
    assert not np.any((times >= 20.0) & (times < 25.0)) and times.max() < 28.0
    expected = [i * 0.5 for i in range(56) if not 20.0 <= i * 0.5 < 25.0]
    assert len(expected) - 3 <= len(times) <= len(expected)
    assert [p.seq for p in got] == list(range(1, len(got) + 1))
    world = World(SCENARIO)
    for p in got:
        pts = np.asarray(p.soundings, dtype=float)
        assert p.north_m == pytest.approx(1.5 * p.t_s) and len(pts) == SCENARIO.multibeam.beams
        if abs(p.north_m - 40.0) > 10.0:  # clear of the box (whose sides a beam may hit too)
            below = world.depth_below(pts[:, 0], pts[:, 1])
            assert np.abs(below - pts[:, 2]).max() < 0.01
    over = [p for p in got if abs(p.north_m - 40.0) < 2.0]
    assert over and all(
        min(np.abs(np.asarray(p.soundings)[:, 2] - (float(world.seabed_depth(40.0, 0.0)) - 2.0)))
        < 0.05 for p in over)
