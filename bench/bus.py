"""Typed bus against raw Zenoh: throughput and latency on the same payloads, in one run.

    .venv/bin/python bench/bus.py [--n 20000] [--rounds 2000]

A router runs in this process; publisher, subscriber and echo each run in their own process
and join it over loopback TCP, as services do. Raw Zenoh sends pre-encoded bytes and handles
them in a plain zenoh-python callback (its default); the typed path encodes the model, hands
each sample to the event loop, validates it and yields a model. Payloads: a NavState and a
256-beam MultibeamPing. Prints one table; "typed/raw" is the cost of the typed path as a ratio.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime.bus import Bus, BusConfig  # noqa: E402
from runtime.codec import encode, encoding_of  # noqa: E402
from schemas.multibeam import MultibeamPing  # noqa: E402
from schemas.nav import NavState  # noqa: E402
from schemas.topics import Policy, Topic  # noqa: E402

VEHICLE = "bench"


def payload(kind: str):
    if kind == "nav":
        return NavState(t_s=1234.5, north_m=101.25, east_m=-40.5, depth_m=10.02,
                        altitude_m=34.8, heading_rad=1.5708, surge_mps=1.5,
                        depth_rate_mps=0.01, yaw_rate_rps=0.0)
    rng = np.random.default_rng(0)
    pts = (rng.normal(size=(256, 3)) * [60, 60, 1] + [0, 0, 45]).astype("<f4")
    return MultibeamPing(t_s=1234.5, seq=7, north_m=101.25, east_m=-40.5, depth_m=10.0,
                         heading_rad=1.5708, beams=256, soundings=pts)


def topics(kind: str) -> tuple[Topic, Topic]:
    """(forward, back) bench topics, lossless so that throughput counts every message."""
    t = type(payload(kind))
    fwd = Topic(f"bench_{kind}", f"auv/{{vehicle}}/bench/{kind}", "bench", t, Policy.LOSSLESS,
                capacity=4096)
    back = Topic(f"bench_{kind}_back", f"auv/{{vehicle}}/bench/{kind}/back", "bench", t,
                 Policy.LOSSLESS, capacity=4096)
    return fwd, back


def raw_session(endpoint: str) -> zenoh.Session:
    return zenoh.open(BusConfig(connect=(endpoint,)).to_zenoh())


def say(obj) -> None:
    print(json.dumps(obj), flush=True)


# -- roles, each run in its own process ------------------------------------------------------


def raw_sub(endpoint: str, kind: str, n: int) -> None:
    fwd, _ = topics(kind)
    s = raw_session(endpoint)
    done = threading.Event()
    times: list[float] = []

    def cb(sample: zenoh.Sample) -> None:
        sample.payload.to_bytes()
        times.append(time.perf_counter())
        if len(times) == n:
            done.set()

    sub = s.declare_subscriber(fwd.key(VEHICLE), cb)
    time.sleep(0.5)
    say({"ready": True})
    done.wait(120)
    say({"count": len(times), "elapsed_s": times[-1] - times[0]})
    sub.undeclare()
    s.close()


def raw_pub(endpoint: str, kind: str, n: int) -> None:
    fwd, _ = topics(kind)
    s = raw_session(endpoint)
    data = encode(payload(kind))
    pub = s.declare_publisher(fwd.key(VEHICLE), encoding=encoding_of(fwd.type),
                              congestion_control=zenoh.CongestionControl.BLOCK)
    time.sleep(0.5)
    for _ in range(n):
        pub.put(data)
    time.sleep(1.0)
    s.close()


def raw_echo(endpoint: str, kind: str) -> None:
    fwd, back = topics(kind)
    s = raw_session(endpoint)
    pub = s.declare_publisher(back.key(VEHICLE), encoding=encoding_of(back.type),
                              congestion_control=zenoh.CongestionControl.BLOCK, express=True)
    s.declare_subscriber(fwd.key(VEHICLE), lambda sample: pub.put(sample.payload.to_bytes()))
    say({"ready": True})
    sys.stdin.read()
    s.close()


def raw_ping(endpoint: str, kind: str, rounds: int) -> None:
    fwd, back = topics(kind)
    s = raw_session(endpoint)
    data = encode(payload(kind))
    got = threading.Event()
    s.declare_subscriber(back.key(VEHICLE), lambda sample: (sample.payload.to_bytes(), got.set()))
    pub = s.declare_publisher(fwd.key(VEHICLE), encoding=encoding_of(fwd.type),
                              congestion_control=zenoh.CongestionControl.BLOCK, express=True)
    time.sleep(0.5)
    rtts = []
    for i in range(rounds + 100):
        got.clear()
        t0 = time.perf_counter()
        pub.put(data)
        if not got.wait(5):
            continue
        if i >= 100:  # warm-up
            rtts.append(time.perf_counter() - t0)
    say({"rtt_s": rtts})
    s.close()


async def typed_sub(endpoint: str, kind: str, n: int) -> None:
    fwd, _ = topics(kind)
    bus = await Bus.open(BusConfig(connect=(endpoint,)), VEHICLE)
    sub = bus.subscribe(fwd)
    await asyncio.sleep(0.5)
    say({"ready": True})
    times = []
    async for _msg in sub:
        times.append(time.perf_counter())
        if len(times) == n:
            break
    say({"count": len(times), "elapsed_s": times[-1] - times[0]})
    await bus.close()


async def typed_pub(endpoint: str, kind: str, n: int) -> None:
    fwd, _ = topics(kind)
    bus = await Bus.open(BusConfig(connect=(endpoint,)), VEHICLE)
    msg = payload(kind)
    pub = bus.publisher(fwd)
    await asyncio.sleep(0.5)
    for _ in range(n):
        pub.put(msg)
    await asyncio.sleep(1.0)
    await bus.close()


async def typed_echo(endpoint: str, kind: str) -> None:
    fwd, back = topics(kind)
    bus = await Bus.open(BusConfig(connect=(endpoint,)), VEHICLE)
    pub = bus.publisher(back)
    say({"ready": True})
    async for msg in bus.subscribe(fwd):
        pub.put(msg)


async def typed_ping(endpoint: str, kind: str, rounds: int) -> None:
    fwd, back = topics(kind)
    bus = await Bus.open(BusConfig(connect=(endpoint,)), VEHICLE)
    sub = bus.subscribe(back)
    pub = bus.publisher(fwd)
    msg = payload(kind)
    await asyncio.sleep(0.5)
    rtts = []
    for i in range(rounds + 100):
        t0 = time.perf_counter()
        pub.put(msg)
        try:
            await sub.next(timeout_s=5)
        except TimeoutError:
            continue
        if i >= 100:
            rtts.append(time.perf_counter() - t0)
    say({"rtt_s": rtts})
    await bus.close()


ROLES = {
    ("raw", "sub"): raw_sub, ("raw", "pub"): raw_pub, ("raw", "echo"): raw_echo,
    ("raw", "ping"): raw_ping, ("typed", "sub"): typed_sub, ("typed", "pub"): typed_pub,
    ("typed", "echo"): typed_echo, ("typed", "ping"): typed_ping,
}


def run_role(mode: str, role: str, endpoint: str, kind: str, n: int) -> None:
    fn = ROLES[(mode, role)]
    args = (endpoint, kind) if role == "echo" else (endpoint, kind, n)
    if mode == "typed":
        asyncio.run(fn(*args))
    else:
        fn(*args)


# -- orchestration ---------------------------------------------------------------------------


def spawn(mode: str, role: str, endpoint: str, kind: str, n: int) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, __file__, "--role", role, "--mode", mode, "--endpoint", endpoint,
         "--kind", kind, "--n", str(n)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=ROOT,
    )


def read_json(proc: subprocess.Popen) -> dict:
    line = proc.stdout.readline()
    if not line:
        raise RuntimeError(f"bench process {proc.args} said nothing (exit {proc.poll()})")
    return json.loads(line)


def throughput(endpoint: str, mode: str, kind: str, n: int) -> float:
    sub = spawn(mode, "sub", endpoint, kind, n)
    read_json(sub)
    pub = spawn(mode, "pub", endpoint, kind, n)
    result = read_json(sub)
    pub.wait(60)
    sub.wait(60)
    if result["count"] != n:
        raise RuntimeError(f"{mode} {kind}: {result['count']} of {n} arrived")
    return (n - 1) / result["elapsed_s"]


def latency(endpoint: str, mode: str, kind: str, rounds: int) -> tuple[float, float]:
    echo = spawn(mode, "echo", endpoint, kind, 0)
    read_json(echo)
    ping = spawn(mode, "ping", endpoint, kind, rounds)
    rtts = read_json(ping)["rtt_s"]
    ping.wait(60)
    echo.stdin.close()
    echo.terminate()
    echo.wait(10)
    one_way = sorted(r / 2 for r in rtts)
    p99 = one_way[min(len(one_way) - 1, int(0.99 * len(one_way)))]
    return statistics.median(one_way), p99


async def orchestrate(n: int, rounds: int) -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    endpoint = f"tcp/127.0.0.1:{port}"
    router = await Bus.open(BusConfig(mode="router", listen=(endpoint,)), VEHICLE)
    print(f"auv-backseat bus benchmark: router in-process, clients in their own processes, "
          f"{os.cpu_count()} cores; {n} messages for throughput, {rounds} round trips for "
          f"latency (one way = half the round trip)\n")
    header = (f"{'payload':8} {'bytes':>6} {'path':6} {'msg/s':>9} {'MB/s':>7} "
              f"{'p50 us':>8} {'p99 us':>8}")
    print(header)
    print("-" * len(header))
    ratios = {}
    for kind in ("nav", "ping"):
        size = len(encode(payload(kind)))
        res = {}
        for mode in ("raw", "typed"):
            rate = await asyncio.to_thread(throughput, endpoint, mode, kind, n)
            p50, p99 = await asyncio.to_thread(latency, endpoint, mode, kind, rounds)
            res[mode] = (rate, p50, p99)
            print(f"{kind:8} {size:6d} {mode:6} {rate:9.0f} {rate * size / 1e6:7.1f} "
                  f"{p50 * 1e6:8.0f} {p99 * 1e6:8.0f}")
        ratios[kind] = (res["raw"][0] / res["typed"][0], res["typed"][1] / res["raw"][1],
                        res["typed"][2] / res["raw"][2])
    print("\ntyped/raw cost (1.0 = as fast as raw Zenoh; goal for nav: under 2.0)")
    for kind, (thr, p50, p99) in ratios.items():
        print(f"  {kind:5}  throughput {thr:4.2f}x   latency p50 {p50:4.2f}x   p99 {p99:4.2f}x")
    await router.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=2000)
    ap.add_argument("--role")
    ap.add_argument("--mode")
    ap.add_argument("--endpoint")
    ap.add_argument("--kind")
    args = ap.parse_args()
    if args.role:
        run_role(args.mode, args.role, args.endpoint, args.kind, args.n)
    else:
        asyncio.run(orchestrate(args.n, args.rounds))


if __name__ == "__main__":
    main()
