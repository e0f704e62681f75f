"""The typed bus between real processes, through a real router on loopback."""

from __future__ import annotations

import asyncio
import itertools
import time

import pytest
import zenoh

from runtime.bus import Bus, QueryFailed
from runtime.codec import encode, encoding_of
from schemas.health import Health
from schemas.nav import NavState, Setpoint
from schemas.topics import HEALTH, NAV, message_types
from tests.conftest import start_service, wait_present
from tests.helpers.examples import example
from tests.helpers.messages import ADD, ECHO_IN, ECHO_OUT, FLOOD, REPORT, RETAINED, STATE, Probe

pytestmark = pytest.mark.timeout(90)

SERVICES = "tests.helpers.services"


def nav(t: float) -> NavState:
    return NavState(t_s=t, north_m=1.0, east_m=2.0, depth_m=10.0, altitude_m=30.0,
                    heading_rad=0.5, surge_mps=1.5, depth_rate_mps=0.0)


async def test_every_schema_round_trips_between_processes(procs, endpoint, client: Bus):
    types = [*message_types(), Probe]
    subs = {t.__name__: client.subscribe(ECHO_OUT[t.__name__]) for t in types}
    start_service(procs, endpoint, f"{SERVICES}:Echo", "--clock", "wall")
    await wait_present(client, "echo")
    for t in types:
        client.publisher(ECHO_IN[t.__name__]).put(example(t))
    for t in types:
        got = await subs[t.__name__].next(timeout_s=10)
        assert type(got) is t
        assert encode(got) == encode(example(t)), t.__name__


async def test_bad_payloads_are_counted_and_good_ones_still_flow(procs, endpoint, client: Bus):
    out = client.subscribe(ECHO_OUT["NavState"])
    health = client.subscribe(HEALTH, service="echo")
    start_service(procs, endpoint, f"{SERVICES}:Echo", "--clock", "wall")
    await wait_present(client, "echo")
    key = ECHO_IN["NavState"].key("t1")
    bad_version = encode(nav(1.0)).replace(b'"schema_version":1', b'"schema_version":7')
    sp = Setpoint(t_s=0, heading_rad=0, depth_m=5, surge_mps=1)
    raw = client.session
    raw.put(key, b"\x00\xffnot json at all")
    raw.put(key, encode(sp), encoding=encoding_of(Setpoint))  # another schema, labelled
    raw.put(key, encode(sp))  # another schema, unlabelled
    raw.put(key, bad_version)
    raw.put(key, b'{"t_s": NaN}')
    client.publisher(ECHO_IN["NavState"]).put(nav(2.0))
    got = await out.next(timeout_s=10)
    assert got.t_s == 2.0

    expected = {"garbage": 1, "wrong_schema": 1, "invalid": 2, "unknown_version": 1}
    deadline = time.monotonic() + 10
    seen: dict[str, int] = {}
    while time.monotonic() < deadline:
        rec: Health = await health.next(timeout_s=5)
        row = next((c for c in rec.topics if c.key == key and c.direction == "in"), None)
        if row is not None:
            seen = row.rejected
            if seen == expected and row.messages == 1:
                break
    assert seen == expected
    assert rec.state == "running"
    # and it still relays afterwards
    client.publisher(ECHO_IN["NavState"]).put(nav(3.0))
    assert (await out.next(timeout_s=10)).t_s == 3.0


async def test_late_subscriber_gets_the_retained_state(procs, endpoint, client: Bus):
    start_service(procs, endpoint, f"{SERVICES}:Adder", "--clock", "wall")
    await wait_present(client, "adder")
    await asyncio.sleep(1.0)  # long after its only publication
    late = client.subscribe(RETAINED)
    got = await late.next(timeout_s=10)
    assert got.seq == 42


async def test_queryable_answers_refuses_and_serves_concurrently(procs, endpoint, client: Bus):
    start_service(procs, endpoint, f"{SERVICES}:Adder", "--clock", "wall")
    await wait_present(client, "adder")
    reply = await client.query(ADD, Probe(seq=41), timeout_s=5)
    assert reply.seq == 42

    with pytest.raises(QueryFailed) as err:
        await client.query(ADD, Probe(seq=-3), timeout_s=5)
    assert err.value.reason == "negative"

    # An invalid request is refused with a reason, and the service goes on.
    replies = list(client.session.get(ADD.key("t1"), payload=b"{oops", timeout=5))
    assert len(replies) == 1 and replies[0].err is not None
    assert b"invalid_request" in replies[0].err.payload.to_bytes()

    # Eight slow queries at once finish in about the time of one.
    t0 = time.monotonic()
    answers = await asyncio.gather(
        *(client.query(ADD, Probe(seq=i, values=[1.0]), timeout_s=10) for i in range(8))
    )
    assert [a.seq for a in answers] == [i + 1 for i in range(8)]
    assert time.monotonic() - t0 < 4.0

    with pytest.raises(QueryFailed) as err:
        await client.query(ADD, Probe(seq=1, values=[3.0]), timeout_s=1.0)
    assert err.value.reason == "timeout"


async def test_query_without_a_queryable_fails_fast(client: Bus):
    t0 = time.monotonic()
    with pytest.raises(QueryFailed) as err:
        await client.query(ADD, Probe(seq=1), timeout_s=5.0)
    assert err.value.reason == "no_queryable"
    assert time.monotonic() - t0 < 4.0


async def test_slow_consumer_of_latest_only_stream(procs, endpoint, client: Bus):
    reports = client.subscribe(REPORT, service="slow")
    start_service(procs, endpoint, f"{SERVICES}:SlowConsumer", "--clock", "wall",
                  "--param", "work_s=0.3", name="slow")
    ready = await reports.next(timeout_s=20)  # sent once it has subscribed
    assert ready.note == "ready"
    pub = client.publisher(STATE)
    n = 20_000
    for i in range(n):
        pub.put(nav(float(i)))
        if i % 1000 == 0:
            await asyncio.sleep(0)  # let our own session breathe
    await asyncio.sleep(1.0)
    pub.put(nav(float(n)))  # the newest, sent after the burst
    handled: list[Probe] = []
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline:
        p = await reports.next(timeout_s=15)
        handled.append(p)
        if p.seq == n:
            break
    seqs = [p.seq for p in handled]
    assert seqs[-1] == n, seqs
    # It handled a handful, not twenty thousand: the rest were superseded, not queued.
    assert len(seqs) < 30
    assert seqs == sorted(seqs)
    growth_kb = max(p.rss_kb for p in handled) - ready.rss_kb
    assert growth_kb < 30_000, growth_kb


async def test_clock_at_speed_50_and_a_mission_time_timer(procs, endpoint, client: Bus):
    reports = client.subscribe(REPORT, service="ticker")
    start_service(procs, endpoint, f"{SERVICES}:ClockMaster", "--clock", "wall",
                  "--param", "speed=50")
    start_service(procs, endpoint, f"{SERVICES}:Ticker", "--param", "period_s=2.0")
    first = await reports.next(timeout_s=20)
    probes = [first]
    while probes[-1].wall - first.wall < 4.0:
        probes.append(await reports.next(timeout_s=5))
    span_t = probes[-1].t_s - first.t_s
    span_wall = probes[-1].wall - first.wall
    assert span_t / span_wall == pytest.approx(50.0, rel=0.05)
    rate = (len(probes) - 1) / span_t  # ticks per mission second
    assert rate == pytest.approx(1 / 2.0, rel=0.05)
    gaps = sorted(b.t_s - a.t_s for a, b in itertools.pairwise(probes))
    assert gaps[len(gaps) // 2] == pytest.approx(2.0, rel=0.05), gaps


async def test_nav_publisher_and_typed_subscriber_in_process(client: Bus):
    sub = client.subscribe(NAV)
    client.publisher(NAV).put(nav(5.0))
    assert (await sub.next(timeout_s=5)).t_s == 5.0
    with pytest.raises(TypeError):
        client.publisher(NAV).put(Setpoint(t_s=0, heading_rad=0, depth_m=1, surge_mps=1))


def test_zenoh_config_has_no_scouting():
    from runtime.bus import BusConfig

    conf = BusConfig(connect=("tcp/127.0.0.1:1",)).to_zenoh()
    assert conf.get_json("scouting/multicast/enabled") == "false"
    assert isinstance(conf, zenoh.Config)


async def test_close_does_not_hang_while_zenoh_waits_for_room(procs, endpoint, router):
    from runtime.bus import BusConfig

    start_service(procs, endpoint, f"{SERVICES}:Flooder", "--clock", "wall")
    bus = await Bus.open(BusConfig(mode="client", connect=(endpoint,)), "t1")
    stalled = bus.subscribe(FLOOD)
    first = await stalled.next(timeout_s=20)  # the flood reaches us...
    await asyncio.sleep(1.0)  # ...and we stop reading: Zenoh's thread now waits for room
    assert stalled._channel.waits >= 1
    t0 = time.monotonic()
    await bus.close()
    assert time.monotonic() - t0 < 5.0
    assert first.seq >= 0


async def test_a_raw_listener_that_fell_behind_does_not_block_its_own_puts(
        procs, endpoint, client: Bus):
    """A lossless subscription to every key, full and not read (a recorder behind), would
    once block the same process's own puts, and its loop for good: it hears only others."""
    reports = client.subscribe(REPORT, service="selflistener")
    start_service(procs, endpoint, f"{SERVICES}:SelfListener", "--clock", "wall")
    first: Probe = await reports.next(timeout_s=30)
    state = client.publisher(STATE)
    nav = NavState(t_s=0.0, north_m=0.0, east_m=0.0, depth_m=1.0, altitude_m=30.0,
                   heading_rad=0.0, surge_mps=0.0, depth_rate_mps=0.0, yaw_rate_rps=0.0)
    got = [first]
    while got[-1].seq < 2000:
        state.put(nav)  # for when it reads again
        got.append(await reports.next(timeout_s=10))
    assert [p.seq for p in got] == list(range(first.seq, 2001))
    assert got[-1].note == "own 0"
