"""What every `auv` command is made of, the framework's own and those an installed package
adds (`auv.commands` entry points, as services are found by `auv.services`): a Subcommand,
the one-line refusal, the argument types and client settings commands share, and the one
path by which a command runs a service in the foreground.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import yaml
from pydantic import ValidationError

from runtime import plugins, security
from runtime.runner import EXIT_CONFIG
from schemas.files import FileError, describe
from schemas.launch import DEFAULT_ENDPOINT
from schemas.security import TlsFiles

if TYPE_CHECKING:
    from runtime.bus import BusConfig
    from runtime.service import Service

GROUP = "auv.commands"


class CommandError(Exception):
    """Bad input: `auv` prints this one line on stderr and exits with `status`, no traceback."""

    def __init__(self, message: str, status: int = EXIT_CONFIG) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class Subcommand:
    """One `auv` subcommand: what an `auv.commands` entry point names (the entry point's
    name is the command's)."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]  # the exit status; CommandError for bad input


def installed(reserved: set[str]) -> dict[str, Subcommand]:
    """The commands installed packages add, by name; none may take a name in `reserved`
    (the framework's own). One that cannot be had is left out with a line on stderr."""
    found: dict[str, Subcommand] = {}
    for ep in entry_points(group=GROUP):
        if ep.name in reserved or ep.name in found:
            left_out("command", ep, "the name is taken")
            continue
        command = loaded("command", ep)
        if command is not None and not isinstance(command, Subcommand):
            left_out("command", ep, "not a Subcommand")
        elif command is not None:
            found[ep.name] = command
    return found


def loaded(kind: str, ep: EntryPoint) -> Any | None:
    """What an entry point names; None, with a line on stderr, when it cannot be imported:
    every `auv` command reads the installed entry points, and a broken package must not take
    the other commands with it."""
    try:
        return ep.load()
    except ImportError as exc:
        left_out(kind, ep, exc)
        return None


def left_out(kind: str, ep: EntryPoint, why: object) -> None:
    print(f"auv: {kind} {ep.name} ({ep.value}) left out: {why}", file=sys.stderr)


def fail(message: str, status: int = EXIT_CONFIG) -> int:
    print(f"auv: {message}", file=sys.stderr)
    return status


def speed_arg(text: str) -> float:
    """`--speed K|max`, as the mission clock takes it."""
    from runtime.clock import parse_speed

    try:
        return parse_speed(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def port_arg(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 < port < 65536:
        raise argparse.ArgumentTypeError(f"{port} is not a port (1-65535)")
    return port


def parse_params(params: str | None, param: list[str] | None) -> dict[str, Any]:
    """A service's parameters from `--params JSON` and then each `--param KEY=VALUE`
    (a YAML value); ValueError names the one that is malformed."""
    out: dict[str, Any] = {}
    if params:
        loaded = json.loads(params)
        if not isinstance(loaded, dict):
            raise ValueError("--params must be a JSON object")
        out.update(loaded)
    for item in param or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--param {item!r}: expected KEY=VALUE")
        out[key] = yaml.safe_load(value) if value else ""
    return out


def tls_files(args: argparse.Namespace) -> TlsFiles | None:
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


def open_router_problem(listen: list[str]) -> str | None:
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


def client_bus(args: argparse.Namespace, role: str) -> BusConfig:
    """A client joining `--connect` (default the local vehicle) as `role`, with the
    credentials of `--credentials` or found for that endpoint; FileError when they are bad."""
    from runtime.bus import BusConfig

    endpoint = args.connect or DEFAULT_ENDPOINT
    return BusConfig(connect=(endpoint,), connect_timeout_s=args.connect_timeout,
                     extra=client_security(role, endpoint, args.credentials, args.tls_ca))


def serve_service(spec: str, params: dict[str, Any], bus: Callable[[type[Service]], BusConfig],
                  *, what: str, vehicle: str, name: str | None = None,
                  clock: Literal["sim", "wall"] = "wall", log_level: str = "info",
                  supervised: bool = False) -> int:
    """The one path of every command that runs a service in the foreground: the class that
    `spec` names, its parameters validated, its bus config (`bus`, given the class: a
    FileError there is bad credentials) and service config, served until it ends. Bad
    input raises CommandError before anything starts; `what` names the command in it."""
    from runtime.runner import ServiceConfig, serve

    try:
        cls = plugins.load(spec)
    except plugins.ServiceNotFound as exc:
        raise CommandError(str(exc)) from None
    try:
        validated = cls.Params.model_validate(params)
    except ValueError as exc:  # includes ValidationError
        raise CommandError(f"{what}: {describe(exc) if isinstance(exc, ValidationError) else exc}"
                           ) from None
    try:
        bus_config = bus(cls)
    except FileError as exc:
        raise CommandError(str(exc)) from None
    config = ServiceConfig(name=name or cls.name or spec.rsplit(":", 1)[-1].lower(),
                           vehicle=vehicle, bus=bus_config, clock=clock, log_level=log_level,
                           supervised=supervised)
    return asyncio.run(serve(cls, validated, config))
