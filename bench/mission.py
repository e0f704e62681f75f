"""A whole mission, timed: what the backseat took at each step, and how well it followed.

    .venv/bin/python bench/mission.py [--scenario scenarios/paper-wreck.yaml] [--speed 50]

Flies the scenario with `auv run`'s machinery (router, frontseat and every backseat service
as processes) and prints, from its report: the handover response time (mission time from the
survey's end to the first setpoint), the detection time, the first and total planning time,
the real-time factor achieved, and the cross-track error while following (RMS and max).
"""

from __future__ import annotations

import argparse
import asyncio
import io
import socket
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from runtime import log as logging_setup  # noqa: E402
from runtime.mission.run import run_mission  # noqa: E402
from schemas.report import MissionReport  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper-wreck.yaml"))
    ap.add_argument("--speed", type=float, default=50.0)
    args = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    logging_setup.configure(service="bench", vehicle="auv1", level="error")
    with tempfile.TemporaryDirectory() as tmp:
        report_file = Path(tmp) / "report.json"
        quiet = io.StringIO()
        status = asyncio.run(run_mission(scenario_file=Path(args.scenario), speed=args.speed,
                                         listen=[f"tcp/127.0.0.1:{port}"],
                                         report_file=report_file, plot_file=None,
                                         log_file=None, out=quiet))
        report = MissionReport.model_validate_json(report_file.read_text())
    h, tm, f = report.handover, report.timings, report.following
    mission_s = report.trajectory[-1][0] if report.trajectory else 0.0
    response = (h.first_setpoint_t - h.survey_end_t
                if h.first_setpoint_t is not None and h.survey_end_t is not None else None)
    print(f"mission benchmark: {report.scenario} at speed {args.speed:g}: {report.result} "
          f"(exit {status})\n")
    rows = [
        ("handover response (mission s)", f"{response:.2f}" if response is not None else "-",
         f"deadline {h.deadline:g} s"),
        ("detection (wall s)", f"{tm.detect_s:.3f}" if tm.detect_s is not None else "-", ""),
        ("first plan (wall s)", f"{tm.first_plan_s:.3f}" if tm.first_plan_s else "-", ""),
        ("all planning (wall s)", f"{tm.total_plan_s:.3f}" if tm.total_plan_s else "-",
         f"{sum(p.planning_s > 0 for p in report.plan)} queries"),
        ("real-time factor", f"{mission_s / tm.wall_s:.1f}",
         f"{mission_s:.0f} mission s in {tm.wall_s:.1f} wall s"),
        ("cross-track RMS (m)", f"{f.cross_track_rms_m:.2f}" if f else "-",
         f"max {f.cross_track_max_m:.2f} m over {f.samples} samples" if f else ""),
        ("coverage (%)", f"{report.coverage.final_pct:.2f}",
         f"{report.coverage.survey_pct:.2f} after the survey"),
    ]
    for name, value, note in rows:
        print(f"  {name:32s} {value:>10s}   {note}")


if __name__ == "__main__":
    main()
