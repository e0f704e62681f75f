"""The simulated frontseat as a real process on a real router, driven by a test backseat."""

from __future__ import annotations

import asyncio
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from runtime.bus import Bus
from runtime.codec import encode, encoding_of
from schemas.frontseat import FrontseatCommand, Mode
from schemas.health import Health
from schemas.nav import NavState, Setpoint
from schemas.scenario import Scenario
from schemas.timeline import Timeline
from schemas.topics import FRONTSEAT_COMMAND, HEALTH, NAV, SETPOINT
from tests.conftest import wait_present
from tests.helpers.backseat import TestBackseat, start_frontseat

pytestmark = pytest.mark.timeout(120)


def small(**frontseat) -> Scenario:
    """One lane, 150 m long: the survey ends about two minutes into the mission."""
    return Scenario.model_validate({
        "name": "small", "seed": 3, "start": [-60.0, 30.0],
        "seabed": {"depth": 30.0, "hills": [{"center": [60, 90], "height": 6, "sigma": 30}]},
        "survey": {"area": [[0, 0], [0, 60], [120, 60], [120, 0]], "depth": 6.0,
                   "lane_spacing": 60.0},
        # 2 s is 40 ms of wall time at speed 50: a loaded machine's pause of the test's own
        # backseat is longer, and the frontseat's lockstep waits for it.
        "frontseat": {"handover_deadline": 5.0, "setpoint_timeout": 2.0,
                      "mission_timeout": 600.0, **frontseat},
    })


def heading_error_deg(a_rad: float, b_deg: float) -> float:
    return abs((math.degrees(a_rad) - b_deg + 180) % 360 - 180)


async def test_setpoints_within_the_deadline_give_control(procs, endpoint, client: Bus,
                                                          tmp_path: Path):
    async with TestBackseat(client) as bs:
        proc = start_frontseat(procs, endpoint, small(), speed=50, timeline=tmp_path / "tl.json")
        handover = await bs.wait_event("handover")
        assert handover.deadline_s == pytest.approx(handover.t_s + 5.0)
        assert handover.survey_depth_m == 6.0 and handover.survey_speed_mps == 1.5
        bs.setpoint(90.0, 12.0, 1.2)  # east, deeper, slower
        granted = await bs.wait_event("control_granted", timeout_s=10)
        assert granted.mode is Mode.BACKSEAT
        assert granted.t_s <= handover.deadline_s
        await bs.hold(90.0, 12.0, 1.2, for_s=60.0)
        now = bs.nav[-1]
        assert heading_error_deg(now.heading_rad, 90.0) < 3.0
        assert now.depth_m == pytest.approx(12.0, abs=0.5)
        assert now.surge_mps == pytest.approx(1.2, abs=0.05)
        bs.command("mission_done")
        await bs.wait_mode(Mode.ENDED, timeout_s=30)
    assert await asyncio.to_thread(proc.wait, 20) == 0
    modes = [e.mode for e in Timeline.model_validate_json((tmp_path / "tl.json").read_text()).root]
    assert modes == [Mode.DIVE, Mode.SURVEY, Mode.HANDOVER, Mode.BACKSEAT, Mode.SURFACE,
                     Mode.ENDED]


async def test_silent_backseat_loiters_then_surfaces(procs, endpoint, client: Bus,
                                                     tmp_path: Path):
    timeline_file = tmp_path / "timeline.json"
    async with TestBackseat(client) as bs:
        proc = start_frontseat(procs, endpoint, small(mission_timeout=200.0), speed=50,
                               timeline=timeline_file)
        await bs.wait_mode(Mode.ENDED, timeout_s=60)
    assert await asyncio.to_thread(proc.wait, 20) == 0
    tl = Timeline.model_validate_json(timeline_file.read_text()).root
    assert [e.mode for e in tl] == [Mode.DIVE, Mode.SURVEY, Mode.HANDOVER, Mode.LOITER,
                                    Mode.SURFACE, Mode.ENDED]
    handover, loiter, surface = tl[2], tl[3], tl[4]
    assert loiter.t - handover.t == pytest.approx(5.0, abs=0.5)
    assert surface.t == pytest.approx(200.0, abs=0.5)
    assert "deadline" in loiter.reason and "mission timer" in surface.reason
    # While loitering it flew the idle circle of loiter_radius (25 m) around one centre.
    # (The fixes this test heard: a latest-only stream, of which a loaded host drops many.)
    circling = [n for n in bs.nav if loiter.t + 15 < n.t_s < surface.t]
    assert len(circling) >= 20
    assert circling[-1].t_s - circling[0].t_s > 0.8 * (surface.t - loiter.t - 15)
    x = np.array([n.north_m for n in circling])
    y = np.array([n.east_m for n in circling])
    # least-squares circle: x^2 + y^2 = 2 a x + 2 b y + c
    a, b, c = np.linalg.lstsq(np.column_stack([2 * x, 2 * y, np.ones_like(x)]), x**2 + y**2,
                              rcond=None)[0]
    radii = np.hypot(x - a, y - b)
    assert math.sqrt(c + a**2 + b**2) == pytest.approx(25.0, abs=2.0)
    assert radii.min() > 22.0 and radii.max() < 28.0


async def test_silence_mid_way_gives_loiter_and_a_request_gives_control_back(
        procs, endpoint, client: Bus):
    async with TestBackseat(client) as bs:
        start_frontseat(procs, endpoint, small(), speed=50)
        await bs.wait_event("handover")
        await bs.hold(0.0, 6.0, 1.5, for_s=20.0)
        # The fix the last setpoint answered (the frontseat stepped no further without it),
        # not this process's clock, which a loaded host may leave seconds off.
        last_sent = bs.nav[-1].t_s
        timeout = await bs.wait_event("setpoint_timeout", timeout_s=20)
        assert timeout.mode is Mode.LOITER
        assert timeout.t_s - last_sent == pytest.approx(2.0, abs=0.7)
        await bs.clock.sleep(10.0)
        before = len(bs.events)
        bs.command("request_control")
        await bs.hold(180.0, 8.0, 1.5, for_s=30.0)
        after = [e.kind for e in bs.events[before:]]
        # the request arms the grant; the first setpoint after it takes control
        assert after == ["control_requested", "control_granted"], after  # and no timeout since
        assert bs.status is not None and bs.status.mode is Mode.BACKSEAT
        assert heading_error_deg(bs.nav[-1].heading_rad, 180.0) < 3.0


async def test_bad_setpoints_never_break_the_envelope(procs, endpoint, client: Bus):
    scenario = small()
    vehicle = scenario.vehicle
    key = SETPOINT.key("t1")
    nan = encode(Setpoint(t_s=1, heading_rad=0, depth_m=5, surge_mps=1)).replace(
        b'"depth_m":5.0', b'"depth_m":NaN')
    async with TestBackseat(client) as bs:
        start_frontseat(procs, endpoint, scenario, speed=50)
        await bs.wait_event("handover")
        bs.setpoint(90.0, 6.0, 1.5)
        await bs.wait_event("control_granted", timeout_s=10)
        # Dive far below the seabed, too fast, over the hill; with NaN in between.
        def bad(_nav) -> None:
            client.session.put(key, nan, encoding=encoding_of(Setpoint))
            bs.setpoint(90.0, 500.0, 9.0)

        await bs.answer(bad, for_s=150.0)
        status = bs.status
    assert status is not None
    assert status.setpoints_rejected >= 100 and status.setpoints_clamped >= 100
    nav = [n for n in bs.nav if n.t_s > 1.0]
    assert max(n.depth_m for n in nav) <= vehicle.max_depth
    assert min(n.altitude_m for n in nav) >= vehicle.min_altitude - 0.05
    assert max(abs(n.depth_rate_mps) for n in nav) <= vehicle.max_vertical_speed + 1e-9
    assert max(n.surge_mps for n in nav) <= vehicle.speed + 1e-9
    # and from positions, not only from what it reports of itself
    for a, b in itertools.pairwise(nav):
        if b.t_s - a.t_s > 0.05:
            rate = abs(b.depth_m - a.depth_m) / (b.t_s - a.t_s)
            assert rate <= vehicle.max_vertical_speed + 1e-6
    # It got as deep as the seabed allowed: the clamp, not a refusal, kept it up.
    assert max(n.depth_m for n in nav) > 20.0


async def test_garbage_on_every_input_topic_is_counted_and_it_flies_on(procs, endpoint,
                                                                       client: Bus):
    health = client.subscribe(HEALTH, service="frontseat")
    nav = client.subscribe(NAV)
    start_frontseat(procs, endpoint, small(), speed=50)
    await wait_present(client, "frontseat")  # subscribed to its inputs
    first = await nav.next(timeout_s=20)
    inputs = {SETPOINT.key("t1"): Setpoint, FRONTSEAT_COMMAND.key("t1"): FrontseatCommand}
    wrong = encode(NavState(t_s=0, north_m=0, east_m=0, depth_m=0, heading_rad=0,
                            surge_mps=0, depth_rate_mps=0))
    for key in inputs:
        for _ in range(3):
            client.session.put(key, b"\xde\xad\xbe\xef")
            client.session.put(key, wrong, encoding=encoding_of(NavState))
            client.session.put(key, json.dumps({"schema_version": 9}).encode())
    for _ in range(20):
        rec: Health = await health.next(timeout_s=5)
        rows = {c.key: c for c in rec.topics if c.direction == "in"}
        if all(k in rows and sum(rows[k].rejected.values()) >= 9 for k in inputs):
            break
    for key in inputs:
        assert rows[key].rejected == {"garbage": 3, "wrong_schema": 3, "unknown_version": 3}
    assert rec.state == "running"
    later = first  # and it still flies, after all of them
    while later.t_s <= rec.t_s:
        later = await nav.next(timeout_s=10)


async def test_the_same_timeline_at_speed_2_and_50(procs, client: Bus, tmp_path: Path):
    from tests.conftest import free_port

    # about 50 s of mission: dive, one 40 m lane, handover, loiter, surface
    tiny = Scenario.model_validate({
        "name": "tiny", "seed": 5, "start": [-20.0, 20.0],
        "vehicle": {"min_turn_radius": 5.0},
        "seabed": {"depth": 25.0},
        "survey": {"area": [[0, 0], [0, 40], [20, 40], [20, 0]], "depth": 3.0,
                   "lane_spacing": 40.0},
        "frontseat": {"handover_deadline": 3.0, "mission_timeout": 40.0},
    })
    runs = {}
    for speed in (2, 50):  # 2: real time's pace, in half the wall time
        ep = f"tcp/127.0.0.1:{free_port()}"
        path = tmp_path / f"timeline-{speed}.json"
        # each frontseat alone, as its own router
        runs[speed] = (procs.start("frontseat", "--scenario", str(_write(tmp_path, tiny)),
                                   "--speed", str(speed), "--timeline", str(path),
                                   "--listen", ep, "--vehicle", f"v{speed}", name=f"fs{speed}"),
                       path)
    for proc, _ in runs.values():
        assert await asyncio.to_thread(proc.wait, 90) == 0
    slow, fast = (Timeline.model_validate_json(p.read_text()).root for _, p in runs.values())
    assert [e.mode for e in slow] == [e.mode for e in fast]
    assert [e.mode for e in slow][-3:] == [Mode.LOITER, Mode.SURFACE, Mode.ENDED]
    for a, b in zip(slow, fast, strict=True):
        assert a.t == pytest.approx(b.t, abs=0.2)


def _write(tmp_path: Path, scenario: Scenario) -> Path:
    import yaml

    p = tmp_path / f"{scenario.name}.yaml"
    p.write_text(yaml.safe_dump(scenario.model_dump(mode="json")))
    return p
