"""The simulator on the command line: `auv frontseat`, our simulated frontseat alone until
the vehicle is back on the surface (the `auv.commands` entry point `frontseat`), and `sim`,
the frontseat `auv run` flies with by default (the `auv.frontseats` entry point `sim`).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from runtime import log as logging_setup
from runtime.commands import CommandError, Subcommand, open_router_problem, serve_service, speed_arg
from schemas.launch import DEFAULT_ENDPOINT

if TYPE_CHECKING:
    from runtime.bus import BusConfig
    from runtime.service import Service


def _arguments(f: argparse.ArgumentParser) -> None:
    f.add_argument("--scenario", required=True, metavar="FILE", help="scenario YAML")
    f.add_argument("--speed", type=speed_arg, default=50.0, metavar="K|max",
                   help="the most the mission clock may run (default 50; 1 is real time)")
    f.add_argument("--timeline", metavar="FILE", help="write the mode changes here as JSON")
    f.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="join this router instead of opening one; repeatable")
    f.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help=f"where its own router listens (default {DEFAULT_ENDPOINT})")
    f.add_argument("--vehicle", default="auv1")
    f.add_argument("--log-level", default="info", choices=list(logging_setup.LEVELS))


def cmd_frontseat(args: argparse.Namespace) -> int:
    from runtime.bus import BusConfig
    from schemas.files import FileError, load_yaml
    from schemas.scenario import Scenario

    try:
        scenario = load_yaml(Scenario, args.scenario)
    except FileError as exc:
        raise CommandError(str(exc)) from None

    def bus(_cls: type[Service]) -> BusConfig:
        if args.connect:
            return BusConfig(mode="client", connect=tuple(args.connect))
        listen = args.listen or [DEFAULT_ENDPOINT]  # alone: it is its own router
        if problem := open_router_problem(listen):
            raise CommandError(problem)
        return BusConfig(mode="router", listen=tuple(listen))

    params = {"scenario": scenario, "speed": args.speed, "timeline": args.timeline}
    return serve_service("frontseat", params, bus, what="frontseat", vehicle=args.vehicle,
                         name="frontseat", clock="wall", log_level=args.log_level)


COMMAND = Subcommand("run the simulated frontseat until it is back on the surface", _arguments,
                  cmd_frontseat)


class _Simulated:
    """`auv run --frontseat sim`: ours, which flies at any speed, here and now."""

    help = "our simulated frontseat"
    launch = None  # the mission's own launch file is ours
    real_time_only = False

    def prepare(self, argv: list[str]) -> int | None:
        return None  # nothing to build, nowhere else to go


FRONTSEAT = _Simulated()
