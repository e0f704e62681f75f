"""`auv run`: fly one whole simulated mission, every part its own process, and report on it.

The launcher opens the router and starts the frontseat and every backseat service from
`launch/default.yaml`, each given the scenario's settings; a recorder in this process hears
the mission; the terminal shows its progress; at the end come a summary, the report (design
4.3) and the map. The services' own logs go to a log file beside the report; their warnings
and errors also reach the terminal.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import IO, Any

import structlog

from runtime import plugins, security
from runtime.bus import Bus, BusConfig, BusError
from runtime.clock import speed_text
from runtime.files import write_atomically
from runtime.launch import (
    STOP_SIGNALS,
    Restart,
    Supervisor,
    attach_hint,
    exit_text,
    local_connect,
)
from runtime.mission.configure import PRESENCE, configure_services, mission_setup, with_recorder
from runtime.mission.listener import MissionListener
from runtime.mission.paths import DEFAULT_LAUNCH, find
from runtime.overrides import with_params
from runtime.runner import EXIT_CONFIG, EXIT_NO_BUS
from schemas.files import load_json, load_yaml
from schemas.launch import LaunchFile
from schemas.mission import MissionSetup
from schemas.report import FlownLimits, MissionReport, NavigationRecord, ServiceRestart
from schemas.scenario import Scenario
from schemas.security import TlsFiles
from schemas.system import PRESENCE as PRESENCE_KEY
from schemas.timeline import Timeline

PROGRESS_PERIOD_WALL_S = 1.0
PLAIN_PROGRESS_EVERY_WALL_S = 10.0  # when the terminal cannot redraw a line


class Progress:
    """One line of mission progress: redrawn in place on a terminal, else now and then."""

    def __init__(self, out: IO[str]) -> None:
        self.out = out
        self.tty = out.isatty()
        self._last_plain = -math.inf
        self._last_key: tuple | None = None

    def show(self, rec: MissionListener) -> None:
        st, ms = rec.status, rec.mission
        t = rec.nav.t_s if rec.nav else 0.0
        mode = st.mode.value if st else "-"
        phase = ms.phase.value if ms else "-"
        subs = f"{ms.subareas_done}/{ms.subareas_total}" if ms else "-/-"
        line = (f"t {t:7.0f} s  {mode:8s}  {phase:10s}  subareas {subs:5s}  "
                f"coverage {rec.coverage.percent():5.1f}%  pings {rec.pings}")
        key = (mode, phase, subs)
        now = time.monotonic()
        if self.tty:
            self.out.write("\r" + line + "\x1b[K")
            self.out.flush()
        elif key != self._last_key or now - self._last_plain >= PLAIN_PROGRESS_EVERY_WALL_S:
            self.out.write(line + "\n")
            self.out.flush()
            self._last_plain = now
        self._last_key = key

    def done(self) -> None:
        if self.tty:
            self.out.write("\n")


def summary(report: MissionReport) -> str:
    h, c, lim, tm = report.handover, report.coverage, report.limits, report.timings
    response = (f"{h.first_setpoint_t - h.survey_end_t:.1f} s"
                if h.first_setpoint_t is not None and h.survey_end_t is not None else "none")
    lines = [
        f"mission {report.scenario}: {report.result} - {report.reason}",
        f"  handover: first setpoint {response} after the survey (deadline {h.deadline:g} s, "
        f"{'met' if h.met else 'MISSED'})",
        f"  found: {len(report.targets)} target(s), {len(report.gaps)} gap(s)",
    ]
    for t in report.targets:
        lines.append(f"    target {t.id}: centre [{t.center[0]:.1f}, {t.center[1]:.1f}], "
                     f"{t.size[0]:.1f} x {t.size[1]:.1f} x {t.size[2]:.1f} m, yaw {t.yaw:.0f} deg, "
                     f"top {t.top_depth:.1f} m"
                     + (f", found during the {t.found_in} at t = {t.found_t:.0f} s"
                        if t.found_in not in (None, "survey") else ""))
    kinds = [p.kind for p in report.plan]
    lines += [
        f"  planned: {kinds.count('inspect')} inspection pass(es), {kinds.count('fill')} fill "
        f"lane(s), {kinds.count('transit')} transit(s)",
        f"  coverage: {c.survey_pct:.1f}% after the survey, {c.final_pct:.1f}% at the end",
        "  flown: no record from the frontseat" if lim is None else
        f"  flown: max |vertical speed| {lim.max_vertical_speed:.3f} m/s, min altitude "
        f"{lim.min_altitude if lim.min_altitude is not None else float('nan'):.2f} m, "
        f"max depth {lim.max_depth:.1f} m",
        f"  time: {report.trajectory[-1][0] if report.trajectory else 0:.0f} s of mission in "
        f"{tm.wall_s:.0f} s wall (speed {speed_text(tm.speed)}"
        f"{f', achieved {tm.real_time_factor:g}' if tm.real_time_factor else ''}); detection "
        f"{tm.detect_s if tm.detect_s is not None else float('nan'):.2f} s"
        + (f" (report {1e3 * tm.survey_to_report_s:.0f} ms after the survey's end)"
           if tm.survey_to_report_s is not None else "") + ", planning "
        f"{tm.total_plan_s if tm.total_plan_s is not None else 0:.2f} s",
        f"  lockstep: {tm.lockstep_waits} step(s) held for the backseat, "
        f"{tm.lockstep_wait_s:.2f} s wall in all; {tm.lockstep_lapses} grace(s) missed",
    ]
    if report.restarts:
        lines.append(f"  restarts: {len(report.restarts)}: " + ", ".join(
            f"{r.service} at t = {r.t:.0f} s ({r.reason})" if r.t is not None
            else f"{r.service} before the dive ({r.reason})" for r in report.restarts))
    if report.run_dir:
        lines.append(f"  files: {report.run_dir}")
    return "\n".join(lines)


def new_run_dir(out_dir: Path, scenario: str) -> tuple[str, Path]:
    """This run's id and its own directory under `out_dir/runs`, so that two runs never share
    a log, checkpoint, record or spool; `out_dir/latest` points at the newest."""
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime())
    mission_id = f"{scenario}-{stamp}-{os.getpid()}"
    run_dir = out_dir / "runs" / mission_id
    run_dir.mkdir(parents=True)
    latest = out_dir / "latest"
    tmp = out_dir / f".latest-{os.getpid()}"
    tmp.unlink(missing_ok=True)
    tmp.symlink_to(Path("runs") / mission_id)
    os.replace(tmp, latest)
    return mission_id, run_dir


async def run_mission(*, scenario_file: Path, speed: float, listen: list[str],
                      report_file: Path | None,
                      plot_file: Path | None, log_file: Path | None,
                      record_file: Path | None = None, record_scene: bool = False,
                      tls: TlsFiles | None = None,
                      launch_file: Path = DEFAULT_LAUNCH, sets: list[str] | None = None,
                      out: IO[str] = sys.stdout) -> int:
    """Fly one whole mission and report on it: its files read, its endpoint and run
    directory taken, its services configured, flown, then reported; 0 only when completed."""
    scenario_file = find(scenario_file)
    scenario = load_yaml(Scenario, scenario_file)
    launch = with_params(load_yaml(LaunchFile, find(launch_file)), sets or [])
    out_dir = (report_file.parent if report_file else Path("out")).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    claim = _claim(listen, out)
    if claim is None:
        return EXIT_CONFIG
    mission_id, run_dir = new_run_dir(out_dir, scenario.name)
    if record_file is not None:
        launch = with_recorder(launch, record_file, scene=record_scene)
    setup = mission_setup(launch, scenario, scenario_file, speed, run_dir, mission_id)
    try:
        launch = configure_services(launch, setup)
    except plugins.ServiceNotFound as exc:
        claim.release()
        out.write(f"auv run: {exc}\n")
        return EXIT_CONFIG
    flight = _Flight(launch, scenario, out)
    started = time.monotonic()
    could_not = await flight.fly(listen=listen, tls=tls, claim=claim, speed=speed,
                                 log_file=log_file or run_dir / f"{scenario.name}.log")
    if could_not is not None:
        return could_not
    report = _report(flight, setup, started=started, speed=speed)
    return _conclude(report, flight, scenario, report_file, plot_file, out)


def _claim(listen: list[str], out: IO[str]) -> security.Claim | None:
    """The endpoint taken first: a second `auv run` on it must not touch the files of the
    one that is flying. None (and why, on `out`) when it is taken."""
    try:
        claim = security.Claim(local_connect(listen)[0])
    except security.SecurityError as exc:
        out.write(f"auv run: {exc}\n")
        return None
    left = claim.leftovers
    if any(left.values()):
        out.write(f"auv run: a launcher on this endpoint was killed: ended "
                  f"{len(left['processes'])} process(es) it left, removed "
                  f"{len(left['files'])} password file(s)\n")
    return claim


class _Flight:
    """The mission flown: the launcher supervising every service, this process hearing the
    mission on the router and showing its progress, the services' problems and restarts
    echoed, a signal ending it early."""

    def __init__(self, launch: LaunchFile, scenario: Scenario, out: IO[str]) -> None:
        self.launch, self.scenario, self.out = launch, scenario, out
        self.restarts: list[ServiceRestart] = []
        self.heard: MissionListener | None = None  # the listener, once the router is up
        self.progress = Progress(out)
        self.stopped: list[str] = []  # the signal that stopped it
        self.ended: tuple[str, int] | None = None  # the `ends_launch` service and its exit

    def echo_problems(self, name: str, record: dict[str, Any]) -> None:
        if record.get("level") in ("warning", "error") or record.get("event") == "output":
            self.progress.done()
            text = {k: v for k, v in record.items() if k not in ("wall", "vehicle")}
            self.out.write(f"  [{name}] {text}\n")

    def on_restart(self, r: Restart) -> None:
        nav = self.heard.nav if self.heard else None
        self.restarts.append(ServiceRestart(service=r.service, t=round(nav.t_s, 1) if nav
                                            else None, reason=r.reason))
        self.progress.done()
        self.out.write(f"  [{r.service}] died ({r.reason})"
                       f"{' and is started again' if r.restarted else ''}\n")

    async def fly(self, *, listen: list[str], tls: TlsFiles | None, claim: security.Claim,
                  speed: float, log_file: Path) -> int | None:
        """Until the frontseat's process ends the launch, or a signal comes; None when it
        flew, else the exit status of a run that could not start."""
        out, launch = self.out, self.launch
        with log_file.open("w") as logs:
            # This process hears the mission and announces itself: nothing more.
            me = security.Access(tokens=(PRESENCE_KEY.format(vehicle=launch.vehicle,
                                                             service=PRESENCE),))
            sup = Supervisor(launch, listen=listen, out=logs, on_child_line=self.echo_problems,
                             tls=tls, claim=claim, clients={PRESENCE: me})
            sup.on_restart = self.on_restart
            out.write(f"auv run: {self.scenario.name} at speed {speed_text(speed)}; router "
                      f"{', '.join(listen)}; logs {log_file}\n  {attach_hint(listen)}\n")
            could_not = await self._supervise_and_hear(sup)
            if could_not is not None:
                return could_not
            assert self.heard is not None
            self.progress.show(self.heard)
            self.progress.done()
        self.ended = sup.ended
        return None

    async def _supervise_and_hear(self, sup: Supervisor) -> int | None:
        """The launcher's run, and beside it, once its router is up, this process on the
        bus as itself: the listener and the progress line. A stop signal ends the launch."""
        loop = asyncio.get_running_loop()

        def on_signal(name: str) -> None:
            if not self.stopped:
                self.stopped.append(name)
                sup.finished.set()

        for sig in STOP_SIGNALS:
            loop.add_signal_handler(sig, on_signal, signal.Signals(sig).name)
        bus: Bus | None = None
        try:
            async with asyncio.TaskGroup() as tg:
                supervising = tg.create_task(sup.run())
                ready = tg.create_task(sup.router_ready.wait())
                await asyncio.wait({supervising, ready}, return_when=asyncio.FIRST_COMPLETED)
                if supervising.done():
                    ready.cancel()
                    return supervising.result() or 1
                # This process joins as itself: it may listen, and say that it does.
                assert sup.credentials is not None
                creds = security.load(sup.credentials)
                extra = security.client_config(creds.services[PRESENCE], creds.tls_root_ca)
                attach = sup.connect[0]
                try:
                    bus = await Bus.open(BusConfig(connect=(attach,), extra=extra),
                                         self.launch.vehicle)
                except BusError as exc:
                    self.out.write(f"auv run: cannot join its own router at {attach}: {exc}\n")
                    sup.finished.set()
                    await supervising
                    return EXIT_NO_BUS
                rec = MissionListener(bus, self.scenario)
                self.heard = rec
                recording = tg.create_task(rec.run())

                async def show() -> None:
                    while True:
                        self.progress.show(rec)
                        await asyncio.sleep(PROGRESS_PERIOD_WALL_S)

                showing = tg.create_task(show())
                await supervising
                recording.cancel()
                showing.cancel()
        finally:
            for sig in STOP_SIGNALS:
                loop.remove_signal_handler(sig)
            if bus is not None:
                await bus.close()  # an open session would hold the process at exit
        return None


def _report(flight: _Flight, setup: MissionSetup, *, started: float,
            speed: float) -> MissionReport:
    """The report of what was heard, laid over the frontseat's own files, which are the
    vehicle's record; what was heard on the bus serves when they are missing (a run stopped
    early). Read once everything has stopped: blocking the loop here holds nobody up."""
    timeline_file = Path(setup.file("timeline"))
    trajectory_file = Path(setup.file("trajectory"))
    flown_file = Path(setup.file("flown"))
    navigation_file = Path(setup.file("navigation"))
    timeline = (load_json(Timeline, timeline_file).root
                if timeline_file.exists() else None)
    trajectory = (json.loads(trajectory_file.read_text())
                  if trajectory_file.exists() else None)
    limits = (load_json(FlownLimits, flown_file)
              if flown_file.exists() else None)
    navigation = (load_json(NavigationRecord, navigation_file)
                  if navigation_file.exists() else None)
    rec = flight.heard
    assert rec is not None
    report = rec.report(wall_s=time.monotonic() - started, speed=speed, timeline=timeline,
                        trajectory=trajectory, limits=limits, navigation=navigation,
                        restarts=flight.restarts)
    return report.model_copy(update={"mission_id": setup.mission_id, "run_dir": setup.run_dir})


def _conclude(report: MissionReport, flight: _Flight, scenario: Scenario,
              report_file: Path | None, plot_file: Path | None, out: IO[str]) -> int:
    """The result told (stopped by a signal, or the vehicle's own process dead), the summary
    printed, the report and the map written; 0 only for a completed mission."""
    rec = flight.heard
    assert rec is not None
    if flight.stopped:
        report = report.model_copy(update={"result": "aborted",
                                           "reason": f"stopped by {flight.stopped[0]}"})
    elif flight.ended is not None and flight.ended[1] != 0:
        name, code = flight.ended
        t = f" at t = {rec.nav.t_s:.0f} s" if rec.nav else ""
        why = (f"the {name}, the vehicle's own process, died{t} ({exit_text(code)}): the "
               f"vehicle's state after that is unknown")
        out.write(f"auv run: {why}\n")
        report = report.model_copy(update={"result": "failed", "reason": why})
    out.write(summary(report) + "\n")
    if report_file:
        write_atomically(report_file, report.model_dump_json(indent=1) + "\n")
        out.write(f"  report: {report_file}\n")
    if plot_file:
        from runtime.mission.plot import draw_map

        draw_map(report, scenario, rec.coverage, plot_file)
        out.write(f"  map: {plot_file}\n")
    structlog.get_logger("run").info("run_done", result=report.result)
    return 0 if report.result == "completed" else 1
