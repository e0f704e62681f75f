"""`auv campaign` on the command line (the `auv.commands` entry point `campaign`, design 4.1):
what to fly, where the results go, and which Dask cluster flies it."""

from __future__ import annotations

import argparse
from pathlib import Path

from runtime.commands import CommandError, Subcommand, speed_arg

EXIT_SOME_FAILED = 1
EXIT_INTERRUPTED = 130


def _speed(text: str) -> str:
    speed_arg(text)  # checked as `auv run` will take it; passed on as written
    return text


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"{n} is negative")
    return n


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="*", metavar="SCENARIO|DIR",
                   help="scenario files, and directories of them (their *.yaml)")
    p.add_argument("--random", type=_count, default=0, metavar="N",
                   help="add N seeded random worlds in the real ocean (currents, drift, "
                   "artefacts: sim_frontseat.random_worlds.CAMPAIGN_OCEAN)")
    p.add_argument("--seed", type=_count, default=0, metavar="S",
                   help="the first random world's seed (default 0); then S+1, ...")
    p.add_argument("--out", default="out/campaign", metavar="DIR",
                   help="where each mission's folder, campaign.csv and summary.md go "
                   "(default out/campaign); missions already reported there are not flown")
    p.add_argument("--workers", type=_count, default=2, metavar="K",
                   help="worker processes of the local Dask cluster (default 2)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://HOST:8786) instead of a local cluster; "
                   "each of its workers with this project installed")
    p.add_argument("--speed", type=_speed, default="max", metavar="K|max",
                   help="each mission's clock (default max)")
    p.add_argument("--launch", metavar="FILE",
                   help="the launch file every mission flies (default: `auv run`'s own)")
    p.add_argument("--limit", type=float, default=900.0, metavar="S",
                   help="wall seconds a mission may take before it is stopped (default 900)")


def cmd_campaign(args: argparse.Namespace) -> int:
    from campaign.missions import CampaignInputError, collect
    from campaign.run import CampaignSettings, run

    if not args.inputs and not args.random:
        raise CommandError("campaign: nothing to fly: give scenario files, directories, or "
                           "--random N")
    if args.workers < 1 and not args.scheduler:
        raise CommandError("campaign: --workers must be at least 1")
    try:
        missions = collect(args.inputs, args.random, args.seed)
    except CampaignInputError as exc:
        raise CommandError(f"campaign: {exc}") from None
    out = Path(args.out)
    outcome = run(missions, CampaignSettings(out=out, workers=args.workers,
                                             scheduler=args.scheduler, speed=args.speed,
                                             limit_s=args.limit,
                                             launch=str(Path(args.launch).resolve())
                                             if args.launch else None))
    passed = sum(r.passed for r in outcome.rows)
    print(f"campaign: {passed} of {len(outcome.rows)} passed; flew {outcome.flown} in "
          f"{outcome.wall_s:.0f} s" + (" (interrupted)" if outcome.interrupted else ""))
    print(f"  table: {out / 'campaign.csv'}   summary: {out / 'summary.md'}")
    if outcome.interrupted:
        return EXIT_INTERRUPTED
    return 0 if outcome.clean and len(outcome.rows) == len(missions) else EXIT_SOME_FAILED


COMMAND = Subcommand("fly many missions on Dask, each scored in truth, into one table",
                     _arguments, cmd_campaign)
