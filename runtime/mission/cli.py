"""`auv run` on the command line (the `auv.commands` entry point `run`): its flags, the
frontseat that flies the mission, and the files read before anything starts.

Who may fly it are the `auv.frontseats` entry points, each a frontseat package's own (`sim`,
the default, and `dune`): this module names none of them but the default.
"""

from __future__ import annotations

import argparse
import asyncio
import functools
from importlib.metadata import entry_points
from pathlib import Path
from typing import Protocol

from runtime import log as logging_setup
from runtime import security
from runtime.commands import Subcommand, fail, loaded, speed_arg, tls_files
from runtime.mission.paths import DEFAULT_LAUNCH, DEFAULT_SCENARIO, find
from schemas.files import FileError
from schemas.launch import DEFAULT_ENDPOINT

FRONTSEATS = "auv.frontseats"
DEFAULT_FRONTSEAT = "sim"


class FrontseatChoice(Protocol):
    """What an `auv.frontseats` entry point names: one choice of `auv run --frontseat`."""

    help: str  # a few words for `auv run --help`
    launch: str | None  # its launch file when --launch is not given; None: DEFAULT_LAUNCH
    real_time_only: bool  # it flies in real time only: --speed gives way to 1

    def prepare(self, argv: list[str]) -> int | None:
        """Run in this process before the mission, once its files are read: None to fly it
        here, else the exit status of this same command (`argv`) run where the frontseat
        may fly. CommandError, in one line, when it cannot."""
        ...


@functools.cache
def frontseats() -> dict[str, FrontseatChoice]:
    """The installed frontseats by name, the default first; one that cannot be loaded is
    left out with a line on stderr."""
    found = {ep.name: ep for ep in entry_points(group=FRONTSEATS)}
    out: dict[str, FrontseatChoice] = {}
    for name in sorted(found, key=lambda n: (n != DEFAULT_FRONTSEAT, n)):
        if (choice := loaded("frontseat", found[name])) is not None:
            out[name] = choice
    return out


def _arguments(r: argparse.ArgumentParser) -> None:
    choices = frontseats()
    r.add_argument("--scenario", metavar="FILE",
                   help="scenario YAML (default scenarios/paper-wreck.yaml, the paper's)")
    r.add_argument("--speed", type=speed_arg, default=50.0, metavar="K|max",
                   help="the most the mission clock may run, as a factor of real time "
                   "(default 50; 1 is real time; max: as fast as the lockstep allows)")
    r.add_argument("--report", metavar="FILE", help="write the mission report (JSON) here")
    r.add_argument("--plot", metavar="FILE", help="draw the mission map (PNG) here")
    r.add_argument("--log", metavar="FILE", help="the services' logs (default beside the report)")
    r.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help=f"where the router listens, repeatable (default {DEFAULT_ENDPOINT})")
    r.add_argument("--record", metavar="FILE.mcap", help="record every message into MCAP")
    r.add_argument("--scene", action="store_true",
                   help="with --record: also record the scene in Foxglove's schemas (its 3D "
                        "and Map panels open the recording as `auv foxglove` shows it live)")
    others = "".join(f", or {f.launch} with --frontseat {name}"
                     for name, f in choices.items() if f.launch)
    r.add_argument("--launch", metavar="FILE", help="the vehicle's services and their settings "
                   f"(default {DEFAULT_LAUNCH.as_posix()}{others})")
    r.add_argument("--set", action="append", default=[], metavar="SERVICE.PARAM=VALUE",
                   help="change one service's parameter for this run, repeatable (the value "
                   "is YAML), e.g. --set mission.relocate=false")
    r.add_argument("--frontseat", choices=list(choices), default=DEFAULT_FRONTSEAT,
                   help="who flies the vehicle: " + ", or ".join(
                       f.help + (" (default)" if name == DEFAULT_FRONTSEAT else "")
                       for name, f in choices.items()))
    r.add_argument("--tls-cert", metavar="PEM", help="certificate, for a tls/ --listen")
    r.add_argument("--tls-key", metavar="PEM", help="its private key")
    r.add_argument("--tls-ca", metavar="PEM",
                   help="the CA that signed it, for clients on this machine")


def cmd_run(args: argparse.Namespace) -> int:
    from runtime import plugins
    from runtime.mission.run import run_mission

    if args.scene and not args.record:
        return fail("--scene: goes with --record FILE.mcap")
    frontseat = frontseats()[args.frontseat]
    what = "auv run" + (f" --frontseat {args.frontseat}"
                        if args.frontseat != DEFAULT_FRONTSEAT else "")
    scenario_file = Path(args.scenario or DEFAULT_SCENARIO)
    launch_file = Path(args.launch or frontseat.launch or DEFAULT_LAUNCH)
    try:
        tls = tls_files(args)
        security.check_listen(args.listen or [DEFAULT_ENDPOINT], tls)
        _read_files(scenario_file, launch_file, args.set)
    except (ValueError, security.SecurityError, FileError) as exc:
        return fail(str(exc))
    except plugins.ServiceNotFound as exc:
        return fail(f"{what}: {exc}")
    elsewhere = frontseat.prepare(args.argv)
    if elsewhere is not None:
        return elsewhere
    logging_setup.configure(service="run", vehicle="auv1", level="warning")
    try:
        return asyncio.run(run_mission(
            scenario_file=scenario_file, speed=1.0 if frontseat.real_time_only else args.speed,
            listen=args.listen or [DEFAULT_ENDPOINT],
            report_file=Path(args.report) if args.report else None,
            plot_file=Path(args.plot) if args.plot else None,
            log_file=Path(args.log) if args.log else None,
            record_file=Path(args.record) if args.record else None, record_scene=args.scene,
            tls=tls, launch_file=launch_file, sets=args.set))
    except FileError as exc:
        return fail(str(exc))


def _read_files(scenario_file: Path, launch_file: Path, sets: list[str]) -> None:
    """The scenario and the launch file read, and each service there loaded, before any
    work (DUNE's build for one): FileError, or plugins.ServiceNotFound (MissingExtra when a
    service needs an extra that is not installed)."""
    from runtime.launch import service_classes
    from runtime.overrides import with_params
    from schemas.files import load_yaml
    from schemas.launch import LaunchFile
    from schemas.scenario import Scenario

    load_yaml(Scenario, find(scenario_file))
    launch = load_yaml(LaunchFile, find(launch_file))
    service_classes(launch)
    with_params(launch, sets)


COMMAND = Subcommand("fly a whole simulated mission and report on it", _arguments, cmd_run)
