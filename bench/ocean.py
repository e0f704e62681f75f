"""Whole missions in the real ocean, scored in truth: seeded random worlds with currents, a
drifting navigation and sonar artefacts, each flown by `auv run` and scored against its own
ground truth (scoring/), with the figures broken down by drift, current and artefacts.

    .venv/bin/python bench/ocean.py [--worlds 20] [--seed 2000] [--speed max]
                                    [--set mission.relocate=false] [--out DIR]

Prints a row a world (its ocean, the result, targets at least 1 m tall found and inspected in
truth, the worst pass, false detections, coverage in truth, LOITER entries), then the same
figures over groups of worlds: by navigation drift, by current and by artefacts.
"""

from __future__ import annotations

import argparse
import asyncio
import io
import itertools
import math
import socket
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime import log as logging_setup  # noqa: E402
from runtime.mission.run import run_mission  # noqa: E402
from schemas.report import MissionReport  # noqa: E402
from schemas.scenario import Scenario  # noqa: E402
from schemas.score import Score  # noqa: E402
from scoring import score  # noqa: E402
from sim_frontseat.random_worlds import random_world  # noqa: E402

TALL_M = 1.0  # the claim is over targets at least this tall


@dataclass
class Flown:
    world: Scenario
    report: MissionReport
    score: Score

    @property
    def tall(self) -> list:
        return [t for t in self.score.targets if t.height_m >= TALL_M]

    @property
    def drift_pct(self) -> float:
        """The navigation's drift as the scenario asks it: its consistent part and its random
        walk's RMS over the mission, as % of the distance travelled."""
        nav = self.world.navigation
        k = math.hypot(nav.velocity_scale_error, math.sin(math.radians(nav.heading_bias)))
        t = self.report.trajectory[-1][0] if self.report.trajectory else 1.0
        walk = nav.random_walk * math.sqrt(2 * t) / (self.world.vehicle.speed * t)
        return 100 * (k + walk)


def fly(world: Scenario, speed: float, sets: list[str], out: Path | None) -> Flown:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tempfile.TemporaryDirectory() as tmp:
        home = out / world.name if out else Path(tmp)
        home.mkdir(parents=True, exist_ok=True)
        scenario_file = home / f"{world.name}.yaml"
        scenario_file.write_text(yaml.safe_dump(world.model_dump(mode="json")))
        report_file = home / "report.json"
        asyncio.run(run_mission(
            scenario_file=scenario_file, speed=speed, listen=[f"tcp/127.0.0.1:{port}"],
            report_file=report_file, plot_file=home / "map.png" if out else None,
            log_file=None, sets=sets, out=io.StringIO()))
        report = MissionReport.model_validate_json(report_file.read_text())
    return Flown(world, report, score(report, world))


def row(f: Flown) -> str:
    w, s = f.world, f.score
    tall = f.tall
    worst = max((t.pass_distance_m if t.pass_distance_m is not None else math.inf
                 for t in tall), default=None)
    return (f"{w.name:>10} {math.hypot(*w.ocean.current):5.2f} {f.drift_pct:5.2f} "
            f"{w.navigation.random_walk:5.3f} {100 * w.multibeam.outliers:5.2f} "
            f"{w.multibeam.sound_speed_error:+6.1f} {s.result:>10} "
            f"{sum(t.found for t in tall)}/{len(tall)} {sum(t.inspected for t in tall)}/"
            f"{len(tall)} {'-' if worst is None else f'{worst:5.2f}':>6} "
            f"{len(s.false_detections):3d} {s.coverage.truth_pct:6.2f} {len(s.loiters):3d}")


def summary(name: str, group: list[Flown]) -> str:
    tall = [t for f in group for t in f.tall]
    passes = [t.pass_distance_m for t in tall if t.pass_distance_m is not None]
    completed = sum(f.report.result == "completed" for f in group)
    return (f"{name:>26}: {len(group):2d} worlds, {completed} completed; targets >= 1 m: "
            f"{sum(t.found for t in tall)}/{len(tall)} found, "
            f"{sum(t.inspected for t in tall)}/{len(tall)} inspected within 2 m in truth"
            f" (worst pass {max(passes, default=math.nan):.2f} m); false detections "
            f"{sum(len(f.score.false_detections) for f in group)}; coverage in truth min "
            f"{min((f.score.coverage.truth_pct for f in group), default=math.nan):.2f} %; "
            f"LOITER {sum(len(f.score.loiters) for f in group)}")


def groups(flown: list[Flown]) -> list[tuple[str, list[Flown]]]:
    def band(key, edges, unit):
        out = [(f"{key} {lo:g}-{hi:g}{unit}", [f for f in flown if lo <= value(f, key) < hi])
               for lo, hi in itertools.pairwise(edges)]
        return [(n, g) for n, g in out if g]

    def value(f: Flown, key: str) -> float:
        return {"drift": f.drift_pct, "current": math.hypot(*f.world.ocean.current)
                + (f.world.ocean.tide.amplitude if f.world.ocean.tide else 0.0),
                "outliers": 100 * f.world.multibeam.outliers,
                "|sound speed error|": abs(f.world.multibeam.sound_speed_error)}[key]

    return [("all", flown), *band("drift", [0.0, 0.2, 0.35, 0.5, 10.0], " %"),
            *band("current", [0.0, 0.2, 0.35, 0.6], " m/s"),
            *band("outliers", [0.0, 0.2, 0.4, 1.0], " %"),
            *band("|sound speed error|", [0.0, 2.5, 5.0, 10.0], " m/s")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", type=int, default=20)
    ap.add_argument("--seed", type=int, default=2000, help="the first world's seed")
    ap.add_argument("--speed", default="max")
    ap.add_argument("--set", action="append", default=[], metavar="SERVICE.PARAM=VALUE")
    ap.add_argument("--max-current", type=float, default=0.4, metavar="M/S")
    ap.add_argument("--out", type=Path, help="keep each world's scenario, report and map here")
    args = ap.parse_args()
    from runtime.clock import parse_speed

    speed = parse_speed(args.speed)
    logging_setup.configure(service="bench", vehicle="auv1", level="error")
    print(f"{'world':>10} {'curr':>5} {'drft%':>5} {'walk':>5} {'out%':>5} {'c err':>6} "
          f"{'result':>10} found insp {'worst':>6} {'fd':>3} {'cov%':>6} {'LOI':>3}")
    flown = []
    for seed in range(args.seed, args.seed + args.worlds):
        world = random_world(seed, ocean=True, max_current_mps=args.max_current,
                             drift_pct=(0.1, 0.5), max_outliers=0.005,
                             max_sound_speed_error_mps=5.0)
        f = fly(world, speed, args.set, args.out)
        flown.append(f)
        print(row(f), flush=True)
    print()
    for name, group in groups(flown):
        print(summary(name, group))


if __name__ == "__main__":
    main()
