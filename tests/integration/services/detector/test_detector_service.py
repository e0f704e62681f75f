"""The detector service on a real router: the simulated frontseat flies a small survey with a
target and a skipped lane; the report must match the scenario's ground truth."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from runtime.bus import Bus
from runtime.codec import encode, encoding_of
from schemas.clock import ClockTick
from schemas.compute import ComputeState
from schemas.detection import DetectionReport, DetectRequest
from schemas.frontseat import FrontseatEvent, Mode
from schemas.geometry import contains
from schemas.health import Health
from schemas.mission import MissionSpec
from schemas.multibeam import MultibeamPing
from schemas.scenario import Scenario
from schemas.topics import (
    BATHYMETRY,
    CLOCK,
    COMPUTE,
    DETECT,
    DETECTION,
    FRONTSEAT_EVENT,
    HEALTH,
    MULTIBEAM,
)
from sim_frontseat.payload.world import World
from tests.conftest import start_service
from tests.helpers.backseat import start_frontseat

pytestmark = pytest.mark.timeout(150)

SCENARIO = Scenario.model_validate({
    "name": "detect-me", "seed": 9, "start": [-40.0, 40.0],
    "seabed": {"depth": 32.0, "slope": [0.01, 0.0], "roughness": 0.05},
    "targets": [{"kind": "box", "center": [100.0, 50.0], "size": [12.0, 5.0, 2.0],
                 "yaw": 35.0}],
    "survey": {"area": [[0, 0], [0, 240], [200, 240], [200, 0]], "depth": 8.0,
               "lane_spacing": 80.0, "skip_lanes": [1]},
    "frontseat": {"handover_deadline": 5.0, "mission_timeout": 2000.0},
})


async def test_the_detector_finds_the_target_and_the_skipped_lane(procs, endpoint,
                                                                  client: Bus):
    params = {"mission": MissionSpec.from_scenario(SCENARIO).model_dump(mode="json")}
    reports = client.subscribe(DETECTION)
    bathymetry = client.subscribe(BATHYMETRY)
    health = client.subscribe(HEALTH, service="detector")
    pings = client.subscribe(MULTIBEAM)
    start_service(procs, endpoint, "detector", "--params", json.dumps(params),
                  name="detector")
    # The detector follows the frontseat's clock, so it cannot be up before the frontseat;
    # the frontseat dives once the detector is up, that is, subscribed to the pings.
    start_frontseat(procs, endpoint, SCENARIO, speed=50, wait_for=("detector",))

    # While the survey runs, garbage and malformed pings join the real ones.
    key = send_bad_pings(client, await pings.next(timeout_s=60))
    report: DetectionReport = await reports.next(timeout_s=120)
    model = await bathymetry.next(timeout_s=10)
    world = World(SCENARIO)
    check_the_target(report, world)
    check_the_skipped_lane(report)
    # The seabed model: within a few centimetres of the truth where there were soundings.
    n, e = np.meshgrid(np.linspace(10, 190, 10), np.linspace(5, 60, 6))
    err = model.depth_at(n, e) - world.seabed.depth_at(n, e)
    assert np.abs(err).max() < 0.25

    # The bad pings were refused and counted; the service kept the good ones.
    for _ in range(10):
        rec: Health = await health.next(timeout_s=5)
        row = next(c for c in rec.topics if c.key == key and c.direction == "in")
        if sum(row.rejected.values()) >= 3:
            break
    assert row.rejected == {"garbage": 1, "invalid": 2}
    assert row.messages > 100
    assert rec.state == "running"
    assert "1 refused" in rec.detail  # the one 5 km away

    # Asked again after a pass, it detects over the soundings since: the same target, the
    # same id, nothing new; the answer is also published.
    t = report.targets[0]
    assert report.seq == 0 and report.during == "survey" and report.new_ids == [t.id]
    again = await client.query(DETECT, DetectRequest(t_s=1.0, during="fill", label="fill:0"),
                               timeout_s=30)
    assert again.seq == 1 and again.during == "fill" and again.new_ids == []
    assert again.soundings >= report.soundings  # the vehicle pings on, outside the area here
    assert [x.id for x in again.targets] == [t.id]
    assert math.dist(again.targets[0].center_m, SCENARIO.targets[0].center) < 1.0
    assert again.targets[0].found_in == "survey"
    assert again.targets[0].found_t_s == pytest.approx(report.t_s)
    published = await reports.next(timeout_s=10)
    assert published.seq == 1


def send_bad_pings(client: Bus, first: MultibeamPing) -> str:
    """Garbage, a malformed ping, one with a NaN and one 5 km from the vehicle, on the key
    the real pings come on (returned)."""
    key = MULTIBEAM.key("t1")
    good = json.loads(encode(first))
    bad_shape = dict(good, soundings={"dtype": "<f4", "shape": [2, 2],
                                      "data": "AAAAAAAAAAAAAAAAAAAAAA=="})
    nan = dict(good, soundings=[[1.0, 2.0, float("nan")]])
    far = MultibeamPing(**{**first.model_dump(), "soundings": np.array([[5000, 0, 30]],
                                                                        dtype=np.float32)})
    client.session.put(key, b"not a ping")
    client.session.put(key, json.dumps(bad_shape).encode(), encoding=encoding_of(MultibeamPing))
    client.session.put(key, json.dumps(nan, allow_nan=True).encode())
    client.publisher(MULTIBEAM).put(far)  # well-formed, but 5 km from the vehicle
    return key


def check_the_target(report: DetectionReport, world: World) -> None:
    """One target: centre within 1 m, top within 0.3 m, box within 20%."""
    truth = SCENARIO.targets[0]
    assert len(report.targets) == 1
    t = report.targets[0]
    assert math.dist(t.center_m, truth.center) < 1.0
    assert t.top_depth_m == pytest.approx(float(world.seabed_depth(*truth.center)) - 2.0,
                                          abs=0.3)
    assert t.size_m[0] == pytest.approx(12.0, rel=0.2)
    assert t.size_m[1] == pytest.approx(5.0, rel=0.2)
    yaw_deg = math.degrees(t.yaw_rad) % 180
    assert min(abs(yaw_deg - 35.0), 180 - abs(yaw_deg - 35.0)) < 10.0


def check_the_skipped_lane(report: DetectionReport) -> None:
    """Lanes at east 40 and 200 (lane 1 at 120 left out); each swath reaches
    2 * altitude * tan(60) / 2 to either side, so east 40 + w/2 .. 200 - w/2 is bare."""
    half = (32.0 - 8.0) * math.tan(math.radians(60.0))  # at the shallow (south) end
    assert len(report.gaps) == 1
    gap = report.gaps[0]
    poly = np.asarray(gap.polygon_m)
    probe_n = np.linspace(20, 180, 9)
    inside_band = contains(poly, probe_n, np.full(9, 120.0))
    assert inside_band.all()
    assert not contains(poly, probe_n, np.full(9, 40.0 + half - 10.0)).any()
    assert not contains(poly, probe_n, np.full(9, 200.0 - half + 10.0)).any()
    assert gap.area_m2 == pytest.approx(200 * (160 - 2 * half), rel=0.25)


async def test_a_burst_of_pings_after_the_survey_end_does_not_stall_the_detector(
        procs, endpoint, client: Bus):
    """The survey's end is announced, and then its last pings come in a burst, more than a
    batch, while the report waits for them: the detector keeps turning (its health goes on)
    and reports every sounding. It once spun in its batching loop here, deaf even to SIGINT."""
    params = {"mission": MissionSpec.from_scenario(SCENARIO).model_dump(mode="json"),
              "survey_pings_wait_s": 4.0}
    ticks = client.subscribe(CLOCK)
    compute = client.subscribe(COMPUTE)
    health = client.subscribe(HEALTH, service="detector")
    reports = client.subscribe(DETECTION)
    start_service(procs, endpoint, "tests.helpers.services:ClockMaster", "--clock", "wall",
                  name="clockmaster")
    start_service(procs, endpoint, "detector", "--params", json.dumps(params),
                  name="detector")
    while (await health.next(timeout_s=60)).state != "running":
        pass

    # Announced first: 1000 survey pings, of which only the first 400 ever come, so the
    # report waits its whole 4 s for the rest.
    tick: ClockTick = await ticks.next(timeout_s=10)
    client.publisher(FRONTSEAT_EVENT).put(FrontseatEvent(
        t_s=tick.t_s, kind="survey_done", mode=Mode.HANDOVER, previous_mode=Mode.SURVEY,
        pings=1000))
    while True:  # the detector has heard it: it computes the survey's report
        state: ComputeState = await compute.next(timeout_s=20)
        if state.service == "detector" and state.jobs:
            break

    rng = np.random.default_rng(3)
    beams, count = 256, 400
    across = np.linspace(-40.0, 40.0, beams)
    pub = client.publisher(MULTIBEAM)
    for seq in range(1, count + 1):
        north = 10.0 + 0.4 * seq  # all inside the area
        soundings = np.column_stack([np.full(beams, north), 100.0 + across,
                                     32.0 + rng.normal(0.0, 0.02, beams)]).astype(np.float32)
        pub.put(MultibeamPing(t_s=tick.t_s, seq=seq, north_m=north, east_m=100.0, depth_m=8.0,
                              heading_rad=0.0, beams=beams, soundings=soundings))

    # While the report waits for the missing pings, the service goes on living.
    alive = 0
    while alive < 3:
        rec: Health = await health.next(timeout_s=10)
        alive += rec.state == "running"
    report: DetectionReport = await reports.next(timeout_s=60)
    assert report.during == "survey"
    assert report.soundings == beams * count
