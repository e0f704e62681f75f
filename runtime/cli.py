"""The `auv` command line: the framework's own commands (services, launching, recording,
replay, topics, schemas) and those installed packages add by `auv.commands` entry points
(`auv run`, `auv frontseat`, ...), which this module never imports by name.

Bad input (a file, a parameter, an endpoint) ends with one line on stderr naming what is
wrong and a non-zero status, never a traceback.
"""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from runtime import commands, plugins, security
from runtime import log as logging_setup
from runtime.bus import BusConfig
from runtime.commands import (
    CommandError,
    Subcommand,
    client_bus,
    client_security,
    fail,
    open_router_problem,
    parse_params,
    port_arg,
    serve_service,
    tls_files,
)
from runtime.runner import EXIT_CONFIG
from schemas.files import FileError, load_yaml
from schemas.launch import DEFAULT_ENDPOINT, LaunchFile

if TYPE_CHECKING:
    from runtime.service import Service

CREDENTIALS_HELP = ("the router's credentials file (default: the one its launcher wrote on "
                    "this machine for that endpoint)")


def _service_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument("name", nargs="?", help="an installed service name, or package.module:Class")
    s.add_argument("--list", action="store_true", help="list the installed services")
    s.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help=f"router to join (default {DEFAULT_ENDPOINT}); repeatable")
    s.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="give up joining the router after S seconds (default 10)")
    s.add_argument("--vehicle", default="auv1", help="vehicle namespace (default auv1)")
    s.add_argument("--name", dest="instance", help="instance name (default: the service's)")
    s.add_argument("--clock", choices=["sim", "wall"], default="sim",
                   help="follow the frontseat's mission clock (sim, default) or wall time")
    s.add_argument("--param", action="append", metavar="KEY=VALUE", help="one parameter")
    s.add_argument("--params", metavar="JSON", help="parameters as a JSON object")
    s.add_argument("--log-level", default="info", choices=list(logging_setup.LEVELS))
    s.add_argument("--credentials", metavar="FILE",
                   help="the router's credentials file (default: $AUV_CREDENTIALS, or the "
                        "one its launcher wrote on this machine)")
    s.add_argument("--nice", type=int, default=0, choices=range(20), metavar="N",
                   help="lower the CPU priority of this service's worker processes (its "
                        "heavy computation) by N (0-19); the service itself keeps its own")
    s.add_argument("--supervised", action="store_true", help=argparse.SUPPRESS)


def cmd_service(args: argparse.Namespace) -> int:
    if args.list or not args.name:
        found = plugins.available()
        for name, target in sorted(found.items()):
            print(f"{name:20s} {target}")
        if not found:
            print("no services installed", file=sys.stderr)
        return 0 if args.list else EXIT_CONFIG
    what = f"service {args.name}: params"
    try:
        params = parse_params(args.params, args.param)
    except ValueError as exc:
        return fail(f"{what}: {exc}")
    if args.nice:
        from runtime.workers import lower_workers

        lower_workers(args.nice)
    connect = tuple(args.connect or [DEFAULT_ENDPOINT])

    def bus(cls: type[Service]) -> BusConfig:
        role = "monitor" if cls.observer else "service"
        return BusConfig(mode="client", connect=connect, connect_timeout_s=args.connect_timeout,
                         extra=client_security(role, connect[0], args.credentials))

    return serve_service(args.name, params, bus, what=what, vehicle=args.vehicle,
                         name=args.instance, clock=args.clock, log_level=args.log_level,
                         supervised=args.supervised)


def _launch_arguments(la: argparse.ArgumentParser) -> None:
    la.add_argument("file", help="launch file (YAML)")
    la.add_argument("--listen", action="append", metavar="ENDPOINT",
                    help="where the router listens, instead of the file's; repeatable")
    la.add_argument("--tls-cert", metavar="PEM", help="certificate for tls/ endpoints")
    la.add_argument("--tls-key", metavar="PEM", help="its private key")
    la.add_argument("--tls-ca", metavar="PEM",
                    help="the CA that signed it, for clients on this machine")


def cmd_launch(args: argparse.Namespace) -> int:
    from runtime.launch import launch, service_classes

    try:
        spec = load_yaml(LaunchFile, args.file)
    except FileError as exc:
        return fail(str(exc))
    try:  # every service there installed, with what it needs, before a router opens
        service_classes(spec)
    except plugins.ServiceNotFound as exc:
        return fail(f"{args.file}: {exc}")
    logging_setup.configure(service="launch", vehicle=spec.vehicle, level=spec.log_level)
    try:
        tls = tls_files(args)
        if spec.router is not None:
            security.check_listen(args.listen or spec.router.listen, tls)
    except (ValueError, security.SecurityError) as exc:
        return fail(str(exc))
    return asyncio.run(launch(spec, listen=args.listen, tls=tls))


def _monitor_arguments(m: argparse.ArgumentParser) -> None:
    m.add_argument("--connect", metavar="ENDPOINT",
                   help=f"the vehicle's router (default {DEFAULT_ENDPOINT})")
    m.add_argument("--vehicle", default="auv1")
    m.add_argument("--once", action="store_true", help="print one snapshot and exit")
    m.add_argument("--json", action="store_true", help="with --once: the snapshot as JSON")
    m.add_argument("--refresh", type=float, default=0.5, metavar="S", help="redraw period")
    m.add_argument("--credentials", metavar="FILE", help=CREDENTIALS_HELP)
    m.add_argument("--tls-ca", metavar="PEM", help="CA certificate for a tls/ endpoint")
    m.add_argument("--connect-timeout", type=float, default=10.0, metavar="S")


def cmd_monitor(args: argparse.Namespace) -> int:
    if args.refresh <= 0:
        return fail(f"--refresh must be positive, got {args.refresh:g}")
    params = {"endpoint": args.connect or DEFAULT_ENDPOINT, "once": args.once,
              "json_out": args.json, "refresh_s": args.refresh}
    return serve_service("monitor", params, lambda _cls: client_bus(args, "monitor"),
                         what="monitor", vehicle=args.vehicle, name="monitor",
                         log_level="error")


def _foxglove_arguments(fx: argparse.ArgumentParser) -> None:
    fx.add_argument("--connect", metavar="ENDPOINT",
                    help=f"the vehicle's router (default {DEFAULT_ENDPOINT})")
    fx.add_argument("--vehicle", default="auv1")
    fx.add_argument("--port", type=port_arg, default=8765,
                    help="the WebSocket's port (default 8765)")
    fx.add_argument("--host", default="127.0.0.1",
                    help="where the WebSocket listens (default 127.0.0.1: this machine only)")
    fx.add_argument("--expose", action="store_true",
                    help="with a --host other than loopback: yes, serve the network")
    fx.add_argument("--backlog", type=int, default=1024, metavar="N",
                    help="messages kept for a client that reads slowly; beyond, its oldest "
                         "are dropped (default 1024)")
    fx.add_argument("--ws-tls-cert", metavar="PEM", help="serve wss:// with this certificate")
    fx.add_argument("--ws-tls-key", metavar="PEM", help="its private key")
    fx.add_argument("--credentials", metavar="FILE",
                    help=f"{CREDENTIALS_HELP}; the monitor's identity is used")
    fx.add_argument("--tls-ca", metavar="PEM", help="CA certificate for a tls/ endpoint")
    fx.add_argument("--connect-timeout", type=float, default=10.0, metavar="S")
    fx.add_argument("--log-level", default="info", choices=list(logging_setup.LEVELS))
    fx.add_argument("--supervised", action="store_true", help=argparse.SUPPRESS)


def cmd_foxglove(args: argparse.Namespace) -> int:
    if not (_loopback_host(args.host) or args.expose):
        return fail(f"--host {args.host}: serves the vehicle's data beyond this machine; "
                    f"add --expose if that is meant")
    if (taken := _cannot_listen(args.host, args.port)) is not None:
        return fail(f"--host {args.host} --port {args.port}: cannot listen there ({taken})")
    if bool(args.ws_tls_cert) != bool(args.ws_tls_key):
        return fail("--ws-tls-cert and --ws-tls-key go together")
    for flag, path in (("--ws-tls-cert", args.ws_tls_cert), ("--ws-tls-key", args.ws_tls_key)):
        if path and not os.access(path, os.R_OK):
            return fail(f"{flag} {path}: cannot read it")
    params = {"host": args.host, "port": args.port, "backlog": args.backlog,
              "tls_cert": args.ws_tls_cert, "tls_key": args.ws_tls_key}
    return serve_service("foxglove", params, lambda _cls: client_bus(args, "monitor"),
                         what="foxglove", vehicle=args.vehicle, name="foxglove",
                         log_level=args.log_level, supervised=args.supervised)


def _cannot_listen(host: str, port: int) -> str | None:
    """Why a TCP server could not listen on host:port (in use, no such address), or None."""
    import socket

    try:
        with socket.create_server((host, port)):
            return None
    except OSError as exc:
        return exc.strerror or str(exc)


def _loopback_host(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it resolves to who knows where
        return False


def _record_arguments(rc: argparse.ArgumentParser) -> None:
    rc.add_argument("--out", required=True, metavar="FILE.mcap")
    rc.add_argument("--connect", metavar="ENDPOINT", help=f"default {DEFAULT_ENDPOINT}")
    rc.add_argument("--vehicle", default="auv1")
    rc.add_argument("--scene", action="store_true",
                    help="also record the scene in Foxglove's schemas (3D and Map panels)")
    rc.add_argument("--name", dest="instance", default="recorder",
                    help="its instance name (default recorder)")
    rc.add_argument("--credentials", metavar="FILE")
    rc.add_argument("--tls-ca", metavar="PEM", help="CA certificate for a tls/ endpoint")
    rc.add_argument("--connect-timeout", type=float, default=10.0, metavar="S")
    rc.add_argument("--log-level", default="warning", choices=list(logging_setup.LEVELS))


def cmd_record(args: argparse.Namespace) -> int:
    return serve_service("recorder", {"out": args.out, "foxglove": args.scene},
                         lambda _cls: client_bus(args, "observer"), what="record",
                         vehicle=args.vehicle, name=args.instance, log_level=args.log_level)


def _replay_arguments(rp: argparse.ArgumentParser) -> None:
    rp.add_argument("file", metavar="FILE.mcap")
    rp.add_argument("--speed", type=float, default=1.0, metavar="K",
                    help="K times as fast as it was recorded (default 1)")
    rp.add_argument("--connect", action="append", metavar="ENDPOINT",
                    help="join this router instead of opening one")
    rp.add_argument("--listen", action="append", metavar="ENDPOINT",
                    help=f"where its own router listens (default {DEFAULT_ENDPOINT})")
    rp.add_argument("--vehicle", default="auv1", help="for presence (the keys are recorded)")
    rp.add_argument("--wait-for", action="append", metavar="SERVICE",
                    help="start once this service is up; repeatable")
    rp.add_argument("--wait-timeout", type=float, default=30.0, metavar="S")
    rp.add_argument("--credentials", metavar="FILE")
    rp.add_argument("--foxglove", type=port_arg, nargs="?", const=8765, metavar="PORT",
                    help="also serve it to Foxglove on ws://127.0.0.1:PORT (default 8765), "
                         "and keep serving its last state until Ctrl-C")
    rp.add_argument("--log-level", default="warning", choices=list(logging_setup.LEVELS))


def cmd_replay(args: argparse.Namespace) -> int:
    from runtime.tools.recording import read

    if args.speed <= 0:
        return fail(f"--speed must be positive, got {args.speed:g}")
    listen = args.listen or [DEFAULT_ENDPOINT]
    if not args.connect and (problem := open_router_problem(listen)):
        return fail(problem)
    try:  # a file that is no recording is told before any router opens
        next(iter(read(args.file)), None)
    except FileError as exc:
        return fail(str(exc))
    logging_setup.configure(service="replay", vehicle=args.vehicle, level=args.log_level)
    try:
        return asyncio.run(_replay(args, listen))
    except FileError as exc:
        return fail(str(exc))


async def _replay(args: argparse.Namespace, listen: list[str]) -> int:
    from runtime.bus import Bus, BusError
    from runtime.launch import local_connect
    from runtime.tools.replay import replay, replay_with_bridge

    if args.connect:
        extra = client_security("service", args.connect[0], args.credentials)
        config = BusConfig(connect=tuple(args.connect), extra=extra)
    else:  # alone: its own router, as a recorded vehicle would have
        config = BusConfig(mode="router", listen=tuple(listen))
    try:
        bus = await Bus.open(config, args.vehicle)
    except BusError as exc:
        return fail(str(exc), 3)

    async def wait_for_crew() -> None:
        missing = await bus.wait_for_presence(args.wait_for or [], args.wait_timeout)
        if missing:
            print(f"auv replay: not up after {args.wait_timeout:g} s: {', '.join(missing)}",
                  file=sys.stderr)

    try:
        if args.foxglove is not None:
            endpoint = args.connect[0] if args.connect else local_connect(listen)[0]
            bridge = [sys.executable, "-m", "runtime", "foxglove", "--connect", endpoint,
                      "--vehicle", args.vehicle, "--port", str(args.foxglove),
                      "--log-level", "info", "--supervised",
                      *(("--credentials", args.credentials) if args.credentials else ())]
            return await replay_with_bridge(bus, args.file, speed=args.speed,
                                            bridge=bridge, before=wait_for_crew)
        await wait_for_crew()
        n = await replay(bus, args.file, speed=args.speed)
        await asyncio.sleep(0.5)  # let the last messages leave before the session closes
        print(f"replayed {n} messages from {args.file}", file=sys.stderr)
        return 0
    finally:
        await bus.close()


def _topics_arguments(tp: argparse.ArgumentParser) -> None:
    tp.add_argument("action", choices=["list", "echo", "hz"])
    tp.add_argument("topic", nargs="?", help="a topic name (nav, health, ...) or a key")
    tp.add_argument("--connect", metavar="ENDPOINT", help=f"default {DEFAULT_ENDPOINT}")
    tp.add_argument("--vehicle", default="auv1")
    tp.add_argument("--count", type=int, metavar="N", help="echo: stop after N messages")
    tp.add_argument("--full", action="store_true", help="echo: arrays in full")
    tp.add_argument("--seconds", type=float, metavar="S",
                    help="list: listen this long (default 1); hz: stop after S")
    tp.add_argument("--credentials", metavar="FILE")
    tp.add_argument("--tls-ca", metavar="PEM", help="CA certificate for a tls/ endpoint")
    tp.add_argument("--connect-timeout", type=float, default=10.0, metavar="S")


def cmd_topics(args: argparse.Namespace) -> int:
    from runtime.bus import Bus, BusError
    from runtime.tools import topics as topics_tool

    logging_setup.configure(service="topics", vehicle=args.vehicle, level="error")

    async def go() -> int:
        config = client_bus(args, "monitor")
        try:
            bus = await Bus.open(config, args.vehicle)
        except BusError as exc:
            return fail(str(exc), 3)
        try:
            if args.action == "list":
                return await topics_tool.list_topics(bus, args.seconds or 1.0)
            if not args.topic:
                return fail(f"topics {args.action}: which topic?")
            if args.action == "echo":
                return await topics_tool.echo(bus, args.topic, count=args.count, full=args.full)
            return await topics_tool.hz(bus, args.topic, seconds=args.seconds)
        finally:
            await bus.close()

    try:
        return asyncio.run(go())
    except (FileError, topics_tool.UnknownTopic) as exc:
        return fail(str(exc))


def _schemas_arguments(sc: argparse.ArgumentParser) -> None:
    sc.add_argument("--out", required=True, metavar="DIR")


def cmd_schemas(args: argparse.Namespace) -> int:
    from runtime.tools.schema_export import write_schemas

    out = Path(args.out)
    written = write_schemas(out)
    print(f"wrote {len(written)} JSON Schema files to {out}")
    return 0


# The framework's own, in the order `auv --help` lists them after the installed ones.
FRAMEWORK: dict[str, Subcommand] = {
    "service": Subcommand("run one service in the foreground", _service_arguments, cmd_service),
    "launch": Subcommand("start what a launch file names, supervised, until Ctrl-C",
                      _launch_arguments, cmd_launch),
    "monitor": Subcommand("attach to a running vehicle over Zenoh, read-only, and show it live",
                       _monitor_arguments, cmd_monitor),
    "foxglove": Subcommand("serve the vehicle, read-only, to Foxglove or Lichtblick over the "
                        "Foxglove WebSocket protocol", _foxglove_arguments, cmd_foxglove),
    "record": Subcommand("every message on the vehicle's topics into MCAP", _record_arguments,
                      cmd_record),
    "replay": Subcommand("publish a recording again", _replay_arguments, cmd_replay),
    "topics": Subcommand("list the topics, echo one, or measure its rate", _topics_arguments,
                      cmd_topics),
    "schemas": Subcommand("write a JSON Schema file per message and file model",
                       _schemas_arguments, cmd_schemas),
}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="auv", description="auv-backseat: AUV backseat runtime")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, command in {**commands.installed(set(FRAMEWORK)), **FRAMEWORK}.items():
        parser = sub.add_parser(name, help=command.help)
        command.add_arguments(parser)
        parser.set_defaults(func=command.run)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return int(args.func(args))
    except CommandError as exc:
        return fail(str(exc), exc.status)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
