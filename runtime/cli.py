"""The `auv` command line.

Bad input (a file, a parameter, an endpoint) ends with one line on stderr naming what is
wrong and a non-zero status, never a traceback.
"""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml
from pydantic import ValidationError

from runtime import log as logging_setup
from runtime import security
from runtime.runner import EXIT_CONFIG
from schemas.files import FileError, describe, load_yaml
from schemas.launch import DEFAULT_ENDPOINT, LaunchFile
from schemas.security import TlsFiles

if TYPE_CHECKING:
    from runtime.bus import BusConfig


def _fail(message: str, status: int = EXIT_CONFIG) -> int:
    print(f"auv: {message}", file=sys.stderr)
    return status


def _parse_params(args: argparse.Namespace) -> dict[str, Any]:
    params: dict[str, Any] = {}
    if args.params:
        loaded = json.loads(args.params)
        if not isinstance(loaded, dict):
            raise ValueError("--params must be a JSON object")
        params.update(loaded)
    for item in args.param or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--param {item!r}: expected KEY=VALUE")
        params[key] = yaml.safe_load(value) if value else ""
    return params


def _tls_files(args: argparse.Namespace) -> TlsFiles | None:
    """The router's TLS files from --tls-cert/--tls-key/--tls-ca; both or neither of the pair."""
    if not (args.tls_cert or args.tls_key):
        if args.tls_ca:
            raise ValueError("--tls-ca: goes with --tls-cert and --tls-key")
        return None
    if not (args.tls_cert and args.tls_key):
        raise ValueError("--tls-cert and --tls-key go together")
    # Absolute: the credentials file hands the CA's path to clients started elsewhere.
    return TlsFiles(cert=str(Path(args.tls_cert).resolve()), key=str(Path(args.tls_key).resolve()),
                    ca=str(Path(args.tls_ca).resolve()) if args.tls_ca else None)


def _open_router_problem(listen: list[str]) -> str | None:
    """Why a router without authentication (`auv frontseat`, `auv replay` alone) must not
    listen there: anyone who reached it could command the vehicle."""
    for ep in listen:
        if not security.is_loopback(ep):
            return (f"{ep}: this router has no authentication, so it listens on loopback only;"
                    f" `auv launch` opens one others may join")
    return None


def client_security(role: str, endpoint: str, credentials: str | None = None,
                    tls_ca: str | None = None) -> dict[str, Any]:
    """The Zenoh config a client adds to join a router of ours as `role` (service, monitor,
    or observer: the vehicle's identity when the file has it, else the monitor's):
    credentials from the file given, or $AUV_CREDENTIALS, or the one the launcher wrote for
    that endpoint on this machine; none when there is no such file (a router without
    authentication, e.g. a lone `auv frontseat`)."""

    path = credentials or os.environ.get("AUV_CREDENTIALS")
    if path is None:
        found = security.credentials_file(endpoint)
        if not found.exists():
            return security.tls_client_config(tls_ca) if tls_ca else {}
        path = str(found)
    creds = security.load(path)
    if role == "observer":  # as the vehicle when it may, else as a monitor
        role = "monitor" if creds.service is None else "service"
    return security.client_config(security.identity(creds, role, path),
                                  tls_ca or creds.tls_root_ca)


def _client(args: argparse.Namespace, role: str) -> BusConfig:
    """A client joining `--connect` (default the local vehicle) as `role`, with the
    credentials of `--credentials` or found for that endpoint; FileError when they are bad."""
    from runtime.bus import BusConfig

    endpoint = args.connect or DEFAULT_ENDPOINT
    return BusConfig(connect=(endpoint,), connect_timeout_s=args.connect_timeout,
                     extra=client_security(role, endpoint, args.credentials, args.tls_ca))


def cmd_service(args: argparse.Namespace) -> int:
    from runtime import plugins
    from runtime.bus import BusConfig
    from runtime.runner import ServiceConfig, serve

    if args.list or not args.name:
        found = plugins.available()
        for name, target in sorted(found.items()):
            print(f"{name:20s} {target}")
        if not found:
            print("no services installed", file=sys.stderr)
        return 0 if args.list else EXIT_CONFIG
    try:
        cls = plugins.load(args.name)
    except plugins.ServiceNotFound as exc:
        return _fail(str(exc))
    try:
        raw = _parse_params(args)
        params = cls.Params.model_validate(raw)
    except ValueError as exc:  # includes ValidationError
        detail = describe(exc) if isinstance(exc, ValidationError) else str(exc)
        return _fail(f"service {args.name}: params: {detail}")
    if args.nice:
        from runtime.workers import lower_workers

        lower_workers(args.nice)
    name = args.instance or cls.name or args.name.rsplit(":", 1)[-1].lower()
    connect = tuple(args.connect or [DEFAULT_ENDPOINT])
    try:
        role = "monitor" if cls.observer else "service"
        extra = client_security(role, connect[0], args.credentials)
    except FileError as exc:
        return _fail(str(exc))
    config = ServiceConfig(
        name=name,
        vehicle=args.vehicle,
        bus=BusConfig(mode="client", connect=connect, connect_timeout_s=args.connect_timeout,
                      extra=extra),
        clock=args.clock,
        log_level=args.log_level,
        supervised=args.supervised,
    )
    return asyncio.run(serve(cls, params, config))


def cmd_frontseat(args: argparse.Namespace) -> int:
    from runtime import plugins
    from runtime.bus import BusConfig
    from runtime.runner import ServiceConfig, serve
    from schemas.scenario import Scenario

    try:
        scenario = load_yaml(Scenario, args.scenario)
    except FileError as exc:
        return _fail(str(exc))
    cls = plugins.load("frontseat")
    params = cls.Params.model_validate(
        {"scenario": scenario, "speed": args.speed, "timeline": args.timeline}
    )
    if args.connect:
        bus = BusConfig(mode="client", connect=tuple(args.connect))
    else:  # alone: it is its own router
        listen = args.listen or [DEFAULT_ENDPOINT]
        if problem := _open_router_problem(listen):
            return _fail(problem)
        bus = BusConfig(mode="router", listen=tuple(listen))
    config = ServiceConfig(name="frontseat", vehicle=args.vehicle, bus=bus, clock="wall",
                           log_level=args.log_level)
    return asyncio.run(serve(cls, params, config))


def cmd_launch(args: argparse.Namespace) -> int:
    from runtime.launch import launch

    try:
        spec = load_yaml(LaunchFile, args.file)
    except FileError as exc:
        return _fail(str(exc))
    logging_setup.configure(service="launch", vehicle=spec.vehicle, level=spec.log_level)
    try:
        tls = _tls_files(args)
        if spec.router is not None:
            security.check_listen(args.listen or spec.router.listen, tls)
    except (ValueError, security.SecurityError) as exc:
        return _fail(str(exc))
    return asyncio.run(launch(spec, listen=args.listen, tls=tls))


NETNS_MARK = "AUV_IN_DUNE_NETNS"  # set inside the namespace made for DUNE: never make another


def _in_private_network(args: argparse.Namespace) -> int | None:
    """For `--frontseat dune`: DUNE built (outside, as building may install packages), then
    this same command again inside a private network namespace with only loopback up, as
    DUNE broadcasts on every interface. None when already inside one."""
    from dune_frontseat import dune

    if dune.in_private_network():
        return None
    if os.environ.get(NETNS_MARK):
        return _fail("auv run --frontseat dune: the private network namespace made for DUNE "
                     "still shows other interfaces than loopback")
    try:
        dune.binary()
    except dune.DuneUnavailable as exc:
        return _fail(f"auv run --frontseat dune: {exc}")
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return _fail("auv run --frontseat dune: needs unshare and ip (util-linux, iproute2) "
                     "to give DUNE a private network")
    inner = [sys.executable, "-m", "runtime", *args.argv]
    # unshare says in one line why it cannot (it needs root, or user namespaces). The run
    # inside stops itself on the signals passed on here and writes its report: this process
    # only waits for it, however long (subprocess.run would kill it a quarter second after
    # Ctrl-C).
    child = subprocess.Popen(["unshare", "-n", "sh", "-c", 'ip link set lo up && exec "$@"',
                              "sh", *inner], env={**os.environ, NETNS_MARK: "1"})
    stops = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    previous = {sig: signal.getsignal(sig) for sig in stops}
    for sig in stops:  # passed on (a second Ctrl-C from the terminal is the same to it)
        signal.signal(sig, lambda num, _frame: child.send_signal(num))
    try:
        return child.wait()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def cmd_run(args: argparse.Namespace) -> int:
    from runtime.mission.run import DEFAULT_LAUNCH_DUNE, DEFAULT_SCENARIO, run_mission
    if args.scene and not args.record:
        return _fail("--scene: goes with --record FILE.mcap")
    speed = args.speed
    launch_file = args.launch
    if args.frontseat == "dune":
        outside = _in_private_network(args)
        if outside is not None:
            return outside
        speed = 1.0  # DUNE runs in real time only
        launch_file = launch_file or str(DEFAULT_LAUNCH_DUNE)
    try:
        tls = _tls_files(args)
        security.check_listen(args.listen or [DEFAULT_ENDPOINT], tls)
    except (ValueError, security.SecurityError) as exc:
        return _fail(str(exc))
    logging_setup.configure(service="run", vehicle="auv1", level="warning")
    try:
        return asyncio.run(run_mission(
            scenario_file=Path(args.scenario or DEFAULT_SCENARIO), speed=speed,
            listen=args.listen or [DEFAULT_ENDPOINT],
            report_file=Path(args.report) if args.report else None,
            plot_file=Path(args.plot) if args.plot else None,
            log_file=Path(args.log) if args.log else None,
            record_file=Path(args.record) if args.record else None, record_scene=args.scene,
            tls=tls, **({"launch_file": Path(launch_file)} if launch_file else {})))
    except FileError as exc:
        return _fail(str(exc))


def cmd_monitor(args: argparse.Namespace) -> int:
    from runtime import plugins
    from runtime.runner import ServiceConfig, serve

    if args.refresh <= 0:
        return _fail(f"--refresh must be positive, got {args.refresh:g}")
    cls = plugins.load("monitor")
    try:
        bus = _client(args, "monitor")
    except FileError as exc:
        return _fail(str(exc))
    params = cls.Params.model_validate({"endpoint": bus.connect[0], "once": args.once,
                                        "json_out": args.json, "refresh_s": args.refresh})
    config = ServiceConfig(name="monitor", vehicle=args.vehicle, bus=bus, clock="wall",
                           log_level="error")
    return asyncio.run(serve(cls, params, config))


def cmd_foxglove(args: argparse.Namespace) -> int:
    from runtime import plugins
    from runtime.runner import ServiceConfig, serve

    if not (_loopback_host(args.host) or args.expose):
        return _fail(f"--host {args.host}: serves the vehicle's data beyond this machine; "
                     f"add --expose if that is meant")
    if (taken := _cannot_listen(args.host, args.port)) is not None:
        return _fail(f"--host {args.host} --port {args.port}: cannot listen there ({taken})")
    if bool(args.ws_tls_cert) != bool(args.ws_tls_key):
        return _fail("--ws-tls-cert and --ws-tls-key go together")
    for flag, path in (("--ws-tls-cert", args.ws_tls_cert), ("--ws-tls-key", args.ws_tls_key)):
        if path and not os.access(path, os.R_OK):
            return _fail(f"{flag} {path}: cannot read it")
    cls = plugins.load("foxglove")
    try:
        bus = _client(args, "monitor")
    except FileError as exc:
        return _fail(str(exc))
    try:
        params = cls.Params.model_validate({
            "host": args.host, "port": args.port, "backlog": args.backlog,
            "tls_cert": args.ws_tls_cert, "tls_key": args.ws_tls_key})
    except ValidationError as exc:
        return _fail(f"foxglove: {describe(exc)}")
    config = ServiceConfig(name="foxglove", vehicle=args.vehicle, bus=bus, clock="wall",
                           log_level=args.log_level, supervised=args.supervised)
    return asyncio.run(serve(cls, params, config))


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


def cmd_record(args: argparse.Namespace) -> int:
    from runtime import plugins
    from runtime.runner import ServiceConfig, serve

    cls = plugins.load("recorder")
    try:
        bus = _client(args, "observer")
    except FileError as exc:
        return _fail(str(exc))
    config = ServiceConfig(name=args.instance, vehicle=args.vehicle, clock="wall", bus=bus,
                           log_level=args.log_level)
    return asyncio.run(serve(cls, cls.Params(out=args.out, foxglove=args.scene), config))


def cmd_replay(args: argparse.Namespace) -> int:
    from runtime.bus import Bus, BusConfig, BusError
    from runtime.launch import local_connect
    from runtime.tools.replay import replay, replay_with_bridge

    if args.speed <= 0:
        return _fail(f"--speed must be positive, got {args.speed:g}")
    from runtime.tools.recording import read

    listen = args.listen or [DEFAULT_ENDPOINT]
    if not args.connect and (problem := _open_router_problem(listen)):
        return _fail(problem)
    try:  # a file that is no recording is told before any router opens
        next(iter(read(args.file)), None)
    except FileError as exc:
        return _fail(str(exc))
    logging_setup.configure(service="replay", vehicle=args.vehicle, level=args.log_level)

    async def go() -> int:
        if args.connect:
            extra = client_security("service", args.connect[0], args.credentials)
            config = BusConfig(connect=tuple(args.connect), extra=extra)
        else:  # alone: its own router, as a recorded vehicle would have
            config = BusConfig(mode="router", listen=tuple(listen))
        try:
            bus = await Bus.open(config, args.vehicle)
        except BusError as exc:
            return _fail(str(exc), 3)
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

    try:
        return asyncio.run(go())
    except FileError as exc:
        return _fail(str(exc))


def cmd_topics(args: argparse.Namespace) -> int:
    from runtime.bus import Bus, BusError
    from runtime.tools import topics as topics_tool

    logging_setup.configure(service="topics", vehicle=args.vehicle, level="error")

    async def go() -> int:
        config = _client(args, "monitor")
        try:
            bus = await Bus.open(config, args.vehicle)
        except BusError as exc:
            return _fail(str(exc), 3)
        try:
            if args.action == "list":
                return await topics_tool.list_topics(bus, args.seconds or 1.0)
            if not args.topic:
                return _fail(f"topics {args.action}: which topic?")
            if args.action == "echo":
                return await topics_tool.echo(bus, args.topic, count=args.count, full=args.full)
            return await topics_tool.hz(bus, args.topic, seconds=args.seconds)
        finally:
            await bus.close()

    try:
        return asyncio.run(go())
    except (FileError, topics_tool.UnknownTopic) as exc:
        return _fail(str(exc))


def cmd_schemas(args: argparse.Namespace) -> int:
    from runtime.tools.schema_export import write_schemas

    out = Path(args.out)
    written = write_schemas(out)
    print(f"wrote {len(written)} JSON Schema files to {out}")
    return 0


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 < port < 65536:
        raise argparse.ArgumentTypeError(f"{port} is not a port (1-65535)")
    return port


def _speed(text: str) -> float:
    from runtime.clock import parse_speed

    try:
        return parse_speed(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="auv", description="auv-backseat: AUV backseat runtime")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = sub.add_parser("run", help="fly a whole simulated mission and report on it")
    r.add_argument("--scenario", metavar="FILE",
                   help="scenario YAML (default scenarios/paper-wreck.yaml, the paper's)")
    r.add_argument("--speed", type=_speed, default=50.0, metavar="K|max",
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
    r.add_argument("--launch", metavar="FILE", help="the vehicle's services and their settings "
                   "(default launch/default.yaml, or launch/dune.yaml with --frontseat dune)")
    r.add_argument("--frontseat", choices=["sim", "dune"], default="sim",
                   help="who flies the vehicle: our simulated frontseat (default), or LSTS "
                   "DUNE's simulated LAUV (built once, run in real time inside a private "
                   "network namespace)")
    r.add_argument("--tls-cert", metavar="PEM", help="certificate, for a tls/ --listen")
    r.add_argument("--tls-key", metavar="PEM", help="its private key")
    r.add_argument("--tls-ca", metavar="PEM",
                   help="the CA that signed it, for clients on this machine")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("service", help="run one service in the foreground")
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
    s.set_defaults(func=cmd_service)

    f = sub.add_parser("frontseat", help="run the simulated frontseat until it is back on the "
                       "surface")
    f.add_argument("--scenario", required=True, metavar="FILE", help="scenario YAML")
    f.add_argument("--speed", type=_speed, default=50.0, metavar="K|max",
                   help="the most the mission clock may run (default 50; 1 is real time)")
    f.add_argument("--timeline", metavar="FILE", help="write the mode changes here as JSON")
    f.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="join this router instead of opening one; repeatable")
    f.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help=f"where its own router listens (default {DEFAULT_ENDPOINT})")
    f.add_argument("--vehicle", default="auv1")
    f.add_argument("--log-level", default="info", choices=list(logging_setup.LEVELS))
    f.set_defaults(func=cmd_frontseat)

    la = sub.add_parser("launch", help="start what a launch file names, supervised, until Ctrl-C")
    la.add_argument("file", help="launch file (YAML)")
    la.add_argument("--listen", action="append", metavar="ENDPOINT",
                    help="where the router listens, instead of the file's; repeatable")
    la.add_argument("--tls-cert", metavar="PEM", help="certificate for tls/ endpoints")
    la.add_argument("--tls-key", metavar="PEM", help="its private key")
    la.add_argument("--tls-ca", metavar="PEM",
                   help="the CA that signed it, for clients on this machine")
    la.set_defaults(func=cmd_launch)

    m = sub.add_parser("monitor", help="attach to a running vehicle over Zenoh, read-only, "
                       "and show it live")
    m.add_argument("--connect", metavar="ENDPOINT",
                   help=f"the vehicle's router (default {DEFAULT_ENDPOINT})")
    m.add_argument("--vehicle", default="auv1")
    m.add_argument("--once", action="store_true", help="print one snapshot and exit")
    m.add_argument("--json", action="store_true", help="with --once: the snapshot as JSON")
    m.add_argument("--refresh", type=float, default=0.5, metavar="S", help="redraw period")
    m.add_argument("--credentials", metavar="FILE",
                   help="the router's credentials file (default: the one its launcher wrote "
                        "on this machine for that endpoint)")
    m.add_argument("--tls-ca", metavar="PEM", help="CA certificate for a tls/ endpoint")
    m.add_argument("--connect-timeout", type=float, default=10.0, metavar="S")
    m.set_defaults(func=cmd_monitor)

    fx = sub.add_parser("foxglove", help="serve the vehicle, read-only, to Foxglove or "
                        "Lichtblick over the Foxglove WebSocket protocol")
    fx.add_argument("--connect", metavar="ENDPOINT",
                    help=f"the vehicle's router (default {DEFAULT_ENDPOINT})")
    fx.add_argument("--vehicle", default="auv1")
    fx.add_argument("--port", type=_port, default=8765, help="the WebSocket's port (default 8765)")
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
                    help="the router's credentials file (default: the one its launcher wrote "
                         "on this machine for that endpoint); the monitor's identity is used")
    fx.add_argument("--tls-ca", metavar="PEM", help="CA certificate for a tls/ endpoint")
    fx.add_argument("--connect-timeout", type=float, default=10.0, metavar="S")
    fx.add_argument("--log-level", default="info", choices=list(logging_setup.LEVELS))
    fx.add_argument("--supervised", action="store_true", help=argparse.SUPPRESS)
    fx.set_defaults(func=cmd_foxglove)

    rc = sub.add_parser("record", help="every message on the vehicle's topics into MCAP")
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
    rc.set_defaults(func=cmd_record)

    rp = sub.add_parser("replay", help="publish a recording again")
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
    rp.add_argument("--foxglove", type=_port, nargs="?", const=8765, metavar="PORT",
                    help="also serve it to Foxglove on ws://127.0.0.1:PORT (default 8765), "
                         "and keep serving its last state until Ctrl-C")
    rp.add_argument("--log-level", default="warning", choices=list(logging_setup.LEVELS))
    rp.set_defaults(func=cmd_replay)

    tp = sub.add_parser("topics", help="list the topics, echo one, or measure its rate")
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
    tp.set_defaults(func=cmd_topics)

    sc = sub.add_parser("schemas", help="write a JSON Schema file per message and file model")
    sc.add_argument("--out", required=True, metavar="DIR")
    sc.set_defaults(func=cmd_schemas)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
