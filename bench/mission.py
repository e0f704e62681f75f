"""Whole missions, timed: what the backseat took at each step, how well it followed, and the
pace the clock really kept, at each speed limit, on an idle and on a busy machine.

    .venv/bin/python bench/mission.py [--scenario scenarios/small-box.yaml]
                                      [--speeds 50,max] [--hogs 0,2]

Flies the scenario with `auv run`'s machinery (router, frontseat and every backseat service
as processes) once for each speed and each number of CPU hogs (busy processes started for the
run and killed after it), and prints from each report: the result, LOITER entries, the
real-time factor achieved, the lockstep waits (count, wall time, graces missed), the handover
response, detection and planning times, and the cross-track error while following.
"""

from __future__ import annotations

import argparse
import asyncio
import io
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime import log as logging_setup  # noqa: E402
from runtime.clock import parse_speed, speed_text  # noqa: E402
from runtime.mission.run import run_mission  # noqa: E402
from schemas.frontseat import Mode  # noqa: E402
from schemas.report import MissionReport  # noqa: E402


def fly(scenario: Path, speed: float, hogs: int) -> tuple[int, MissionReport]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    busy = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(hogs)]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            report_file = Path(tmp) / "report.json"
            status = asyncio.run(run_mission(
                scenario_file=scenario, speed=speed, listen=[f"tcp/127.0.0.1:{port}"],
                report_file=report_file, plot_file=None, log_file=None, out=io.StringIO()))
            return status, MissionReport.model_validate_json(report_file.read_text())
    finally:
        for b in busy:
            b.kill()
            b.wait()


def row(speed: float, hogs: int, status: int, r: MissionReport) -> list[str]:
    h, tm, f = r.handover, r.timings, r.following
    response = (h.first_setpoint_t - h.survey_end_t
                if h.first_setpoint_t is not None and h.survey_end_t is not None else None)
    loiters = sum(e.mode is Mode.LOITER for e in r.timeline)
    mission_s = r.trajectory[-1][0] if r.trajectory else 0.0
    return [speed_text(speed), str(hogs), f"{r.result} ({status})", str(loiters),
            f"{tm.real_time_factor or 0:.1f}", f"{mission_s:.0f}/{tm.wall_s:.0f}",
            str(tm.lockstep_waits), f"{tm.lockstep_wait_s:.2f}", str(tm.lockstep_lapses),
            f"{response:.1f}" if response is not None else "-",
            f"{tm.detect_s:.3f}" if tm.detect_s is not None else "-",
            f"{1e3 * tm.survey_to_report_s:.0f}" if tm.survey_to_report_s is not None else "-",
            f"{tm.first_plan_s:.3f}" if tm.first_plan_s else "-",
            f"{tm.total_plan_s:.3f}" if tm.total_plan_s else "-",
            f"{f.cross_track_rms_m:.2f}/{f.cross_track_max_m:.1f}" if f else "-"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "small-box.yaml"))
    ap.add_argument("--speeds", default="50,max", help="comma-separated: K or max")
    ap.add_argument("--hogs", default="0,2", help="comma-separated counts of CPU hogs")
    args = ap.parse_args()
    speeds = [parse_speed(s) for s in args.speeds.split(",")]
    hogs = [int(h) for h in args.hogs.split(",")]
    logging_setup.configure(service="bench", vehicle="auv1", level="error")
    head = ["speed", "hogs", "result", "loiter", "rtf", "mission/wall s", "waits",
            "wait s", "lapses", "handover s", "detect s", "report ms", "1st plan s", "plans s",
            "xtrack m"]
    rows = [head]
    for n in hogs:
        for speed in speeds:
            rows.append(row(speed, n, *fly(Path(args.scenario), speed, n)))
    print(f"mission benchmark: {Path(args.scenario).stem}; rtf = mission s per wall s achieved; "
          "waits = steps the frontseat held for the backseat; report ms = wall from the "
          "survey-done event to the survey's detection report, both as heard on the bus\n")
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    for r in rows:
        print("  " + "  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


if __name__ == "__main__":
    main()
