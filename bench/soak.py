"""A fault soak: small missions flown back to back on one endpoint, each with one fault from
issue 13's table injected at a random moment, and what became of each.

    .venv/bin/python bench/soak.py [--missions 10] [--seed 13] [--speed 50]

Each mission is a seeded small world (one or two lanes, a sonar-off window, a target) flown
by `auv run` as processes. A watcher on the bus waits for a random moment (the survey's end,
the handover, or a few seconds into the backseat's part) and injects the fault: `kill -9` of
a service or of its whole process group, SIGSTOP of the follower for 5 s, hostile messages
from the follower's own identity, `kill -9` of the frontseat or of `auv run` itself. It then
prints the result and its reason, the restarts, whether the result is truthful (completed
only with every subarea flown; the frontseat's death `failed`), and whether anything was left:
a process of the run, or a password file once the run is over (for a killed `auv run`, once
the next run on that endpoint has started).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime import security  # noqa: E402
from runtime.bus import Bus, BusConfig, BusError  # noqa: E402
from schemas.detection import DetectionReport  # noqa: E402
from schemas.health import Health  # noqa: E402
from schemas.planning import FollowPath, Route  # noqa: E402
from schemas.report import MissionReport  # noqa: E402
from schemas.topic import Policy  # noqa: E402
from schemas.topics import DETECTION, FOLLOW_PATH, FRONTSEAT_EVENT, HEALTH  # noqa: E402

FAULTS = ["kill planner", "kill planner group", "kill detector", "kill detector group",
          "stop follower 5 s", "hostile messages", "kill frontseat", "kill auv run",
          "kill follower", "kill mission"]
MOMENTS = ["survey_done", "handover", "control_granted"]


def small_mission(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    north, east = float(rng.uniform(70, 100)), 60.0
    return {
        "name": f"soak-{seed}", "seed": seed, "start": [-40.0, 30.0],
        "seabed": {"depth": float(rng.uniform(26, 34)),
                   "roughness": float(rng.uniform(0.03, 0.08))},
        "targets": [{"kind": "box", "center": [float(rng.uniform(15, north - 25)),
                                               float(rng.uniform(25, 35))],
                     "size": [float(rng.uniform(5, 10)), float(rng.uniform(3, 5)),
                              float(rng.uniform(1.5, 3))], "yaw": float(rng.uniform(0, 180))}],
        "survey": {"area": [[0, 0], [0, east], [north, east], [north, 0]], "depth": 8.0,
                   "lane_spacing": 60.0, "sonar_off": [[north - 20.0, north]]},
        "frontseat": {"mission_timeout": 2400.0},
        "inspection": {"target_clearance": 10.0},
    }


async def join(endpoint: str, within_s: float = 30.0) -> Bus:
    path = security.credentials_file(endpoint)
    deadline = time.monotonic() + within_s
    while True:
        if path.exists():
            try:
                identity = security.identity(security.load(path), "service", path)
                return await Bus.open(BusConfig(connect=(endpoint,), connect_timeout_s=1.0,
                                                extra=security.client_config(identity)), "auv1")
            except (BusError, OSError, ValueError):
                pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"cannot join {endpoint}")
        await asyncio.sleep(0.2)


async def inject(fault: str, bus: Bus, pids: dict[str, int], run: subprocess.Popen,
                 endpoint: str) -> None:
    if fault.startswith("kill ") and fault.endswith(" group"):
        os.killpg(pids[fault.split()[1]], signal.SIGKILL)
    elif fault == "kill auv run":
        os.kill(run.pid, signal.SIGKILL)
    elif fault.startswith("kill "):
        os.kill(pids[fault.split()[1]], signal.SIGKILL)
    elif fault.startswith("stop follower"):
        os.kill(pids["follower"], signal.SIGSTOP)
        try:
            await asyncio.sleep(5.0)
        finally:
            os.kill(pids["follower"], signal.SIGCONT)
    elif fault == "hostile messages":
        own = security.load(security.service_file(security.credentials_file(endpoint),
                                                  "follower"))
        assert own.service is not None
        async with await Bus.open(BusConfig(connect=(endpoint,), extra=security.client_config(
                own.service)), "auv1") as hostile:
            fake = DetectionReport(t_s=1.0, soundings=0, cell_m=5.0, targets=[], gaps=[],
                                   detect_s=0.0)
            path = FollowPath(t_s=1.0, mode="replace", label="hostile", kind="hold",
                              path=Route(path_id="hostile/1", points=np.array(
                                  [[0.0, 0.0, 60.0], [500.0, 0.0, 60.0]]), speed_mps=1.5))
            for _ in range(20):
                hostile.publisher(DETECTION).put(fake)
                hostile.publisher(FOLLOW_PATH).put(path)
                await asyncio.sleep(0.05)


async def fly(seed: int, fault: str, moment: str, speed: str, endpoint: str,
              out_dir: Path) -> dict:
    scenario = out_dir / f"soak-{seed}.yaml"
    scenario.write_text(yaml.safe_dump(small_mission(seed)))
    report_file = out_dir / f"soak-{seed}.json"
    run = subprocess.Popen(  # noqa: ASYNC220 - started once; watched on the bus
        [sys.executable, "-m", "runtime", "run", "--scenario", str(scenario), "--speed", speed,
         "--listen", endpoint, "--report", str(report_file)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    groups: set[int] = set()
    pids: dict[str, int] = {}
    injected = None
    try:
        bus = await join(endpoint)
        async with bus:
            health = bus.subscribe(HEALTH, policy=Policy.LOSSLESS, capacity=4096)
            events = bus.subscribe(FRONTSEAT_EVENT)

            def heard() -> None:
                while True:
                    try:
                        h: Health = health.take_nowait()
                    except IndexError:
                        return
                    pids[h.service] = h.pid
                    groups.add(h.pid)

            async with asyncio.timeout(300):
                while True:
                    ev = await events.next(timeout_s=200)
                    heard()
                    if ev.kind == moment:
                        break
                await asyncio.sleep(random.Random(seed).uniform(0.0, 2.0))
                heard()
                started = time.monotonic()
                await inject(fault, bus, pids, run, endpoint)
                injected = round(time.monotonic() - started, 2)
            if fault != "kill auv run":
                async with asyncio.timeout(300):
                    while run.poll() is None:
                        heard()
                        await asyncio.sleep(0.2)
    except (TimeoutError, RuntimeError) as exc:
        print(f"  seed {seed}: {fault}: {exc!r}", file=sys.stderr)
    text, _ = await asyncio.to_thread(run.communicate, timeout=300)
    result = {"seed": seed, "fault": fault, "moment": moment, "exit": run.returncode,
              "injected_s": injected, "groups": sorted(groups)}
    if report_file.exists():
        report = MissionReport.model_validate_json(report_file.read_text())
        result.update(result_=report.result, reason=report.reason,
                      restarts=[f"{r.service} ({r.reason})" for r in report.restarts],
                      inspected=sum(p.kind == "inspect" for p in report.plan))
    else:
        result.update(result_=None, reason=text.strip().splitlines()[-1] if text else "")
    return result


def truthful(r: dict) -> bool:
    res = r["result_"]
    if r["fault"] == "kill auv run":
        return res is None and r["exit"] == -signal.SIGKILL
    if r["fault"] == "kill frontseat":
        return res == "failed" and r["exit"] != 0
    if res == "completed":
        return r["exit"] == 0 and r["inspected"] >= 1
    return res == "partial" and r["exit"] != 0 and bool(r["reason"])


async def main_async(args: argparse.Namespace) -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    rng = random.Random(args.seed)
    plan = [(args.seed * 100 + k, FAULTS[k % len(FAULTS)], rng.choice(MOMENTS))
            for k in range(args.missions)]
    rng.shuffle(plan)
    rows = []
    with tempfile.TemporaryDirectory(prefix="auv-soak-") as tmp:
        os.environ["AUV_HOME"] = str(Path(tmp) / "home")
        creds_dir = Path(tmp) / "home" / "credentials"
        for seed, fault, moment in plan:
            t0 = time.monotonic()
            r = await fly(seed, fault, moment, args.speed, endpoint, Path(tmp))
            r["wall_s"] = round(time.monotonic() - t0, 1)
            rows.append(r)
        # The last run over (a killed `auv run` is cleaned up by the next launcher on its
        # endpoint: for the last mission, this one), nothing of any run is left, and no
        # password is on disk.
        await asyncio.sleep(1.0)
        last = security.Claim(endpoint)
        cleaned = last.leftovers
        last.release()
        for r in rows:
            r["left"] = sorted({p for g in r["groups"] for p in security.group_members(g)})
        secrets = sorted(p.name for p in creds_dir.glob("*.json")) if creds_dir.exists() else []
    print(f"{'seed':>6} {'fault':22s} {'moment':16s} {'result':10s} {'exit':>4} "
          f"{'truthful':8s} {'left':5s} {'wall s':>6}  reason / restarts")
    for r in rows:
        print(f"{r['seed']:>6} {r['fault']:22s} {r['moment']:16s} {r['result_']!s:10s} "
              f"{r['exit']:>4} {'yes' if truthful(r) else 'NO':8s} "
              f"{len(r['left']) or 'none':5} {r['wall_s']:>6}  {r['reason'][:90]}"
              + (f"; restarts: {', '.join(r.get('restarts') or [])}" if r.get("restarts") else ""))
    print(f"password files left after the soak: {len(secrets)} {secrets if secrets else ''}; "
          f"the last claim of the endpoint ended {len(cleaned['processes'])} process(es) and "
          f"removed {len(cleaned['files'])} file(s)")
    ok = all(truthful(r) and not r["left"] for r in rows) and not secrets
    print(json.dumps({"missions": len(rows), "truthful": sum(truthful(r) for r in rows),
                      "orphans": sum(len(r["left"]) for r in rows),
                      "password_files_left": len(secrets), "ok": ok}))
    return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=10)
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--speed", default="50")
    return asyncio.run(main_async(ap.parse_args()))


if __name__ == "__main__":
    raise SystemExit(main())
