"""How fast the simulated frontseat runs: real-time factor with the multibeam on, and one ping.

    .venv/bin/python bench/frontseat.py [--scenario scenarios/paper-wreck.yaml] [--wall 20]

Three figures on the paper's scenario, in one run:
1. one ping (256 beams cast into the seabed and targets), mean and p95 over the survey;
2. the pure simulation (physics, frontseat logic, multibeam) stepped flat out, no bus;
3. the frontseat service as its own process, asked for an impossible speed so that it runs
   flat out, publishing navigation, clock, status and every ping to a subscriber in this
   process through a router: mission seconds per wall second, from its navigation stamps.
Goal: at least 100x real time.
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime.bus import Bus, BusConfig  # noqa: E402
from schemas.files import load_yaml  # noqa: E402
from schemas.frontseat import Mode  # noqa: E402
from schemas.scenario import Scenario  # noqa: E402
from schemas.topics import MULTIBEAM, NAV  # noqa: E402
from sim_frontseat.simulation import Simulation  # noqa: E402


def bench_pure(scenario: Scenario, wall_s: float) -> tuple[float, list[float], int]:
    sim = Simulation(scenario)
    ping_s: list[float] = []
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < wall_s and sim.mode in (Mode.DIVE, Mode.SURVEY):
        before = sim.pings
        s0 = time.perf_counter()
        sim.step()
        if sim.pings != before:
            ping_s.append(time.perf_counter() - s0)
    wall = time.perf_counter() - t0
    return sim.t / wall, ping_s, sim.pings


async def bench_service(scenario_file: str, wall_s: float) -> tuple[float, int, int]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    endpoint = f"tcp/127.0.0.1:{port}"
    router = await Bus.open(BusConfig(mode="router", listen=(endpoint,)), "bench")
    client = await Bus.open(BusConfig(connect=(endpoint,)), "bench")
    nav = client.subscribe(NAV)
    pings = client.subscribe(MULTIBEAM)
    proc = subprocess.Popen(  # noqa: ASYNC220 - started once, before the measurement
        [sys.executable, "-m", "runtime", "frontseat", "--scenario", scenario_file,
         "--speed", "100000", "--connect", endpoint, "--vehicle", "bench",
         "--log-level", "error"], cwd=ROOT)
    count = {"pings": 0, "soundings": 0}

    async def consume() -> None:
        async for p in pings:
            count["pings"] += 1
            count["soundings"] += len(p.soundings)

    consumer = asyncio.create_task(consume())
    first = await nav.next(timeout_s=60)
    w0 = time.perf_counter()
    last = first
    while time.perf_counter() - w0 < wall_s:
        try:
            last = await nav.next(timeout_s=5)
        except TimeoutError:
            break
    wall = time.perf_counter() - w0
    proc.terminate()
    proc.wait(10)
    consumer.cancel()
    await client.close()
    await router.close()
    return (last.t_s - first.t_s) / wall, count["pings"], count["soundings"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper-wreck.yaml"))
    ap.add_argument("--wall", type=float, default=20.0, help="wall seconds per measurement")
    args = ap.parse_args()
    scenario = load_yaml(Scenario, args.scenario)
    mb = scenario.multibeam
    print(f"frontseat benchmark: scenario {scenario.name}, {mb.beams} beams, {mb.rate:g} Hz "
          f"pings, 10 Hz physics; {args.wall:g} s wall per measurement\n")
    factor, ping_s, n = bench_pure(scenario, args.wall)
    ms = np.asarray(ping_s) * 1e3
    print(f"one ping ({mb.beams} rays)        mean {ms.mean():.2f} ms   p95 "
          f"{np.percentile(ms, 95):.2f} ms   ({n} pings)")
    print(f"simulation alone, no bus        {factor:7.0f}x real time")
    factor, pings, soundings = asyncio.run(bench_service(args.scenario, args.wall))
    print(f"frontseat service on the bus    {factor:7.0f}x real time   ({pings} pings, "
          f"{soundings} soundings received)")
    print("\ngoal: at least 100x real time")


if __name__ == "__main__":
    main()
