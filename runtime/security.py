"""Authentication and access control for the routers `auv run` and `auv launch` open.

Every client proves who it is with a Zenoh user and password; the router's access control
gives the vehicle's services the run of `auv/**`, and a monitor only what it needs to watch:
to subscribe and query (and be sent data, replies and liveliness), never to publish, reply or
declare a queryable. The credentials live in a file of mode 0600 under ~/.auv (or $AUV_HOME),
named after the router's endpoint, where a monitor on the same machine finds them.
Listening beyond loopback needs TLS.
"""

from __future__ import annotations

import ipaddress
import os
import secrets
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from runtime.files import write_atomically
from schemas.files import FileError, describe
from schemas.security import Credentials, Identity

SERVICE_USER = "vehicle"
MONITOR_USER = "monitor"
# Advanced publishers (retained topics) keep their cache under verbatim `@adv` chunks,
# which `**` does not match.
KEYS = ["auv/**", "auv/**/@adv/**", "@adv/**"]
ALL = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
       "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]
WATCH_IN = ["declare_subscriber", "query", "declare_liveliness_subscriber", "liveliness_query"]
WATCH_OUT = ["put", "delete", "reply", "liveliness_token"]


class SecurityError(Exception):
    pass


def home() -> Path:
    return Path(os.environ.get("AUV_HOME", Path.home() / ".auv"))


def _host_port(endpoint: str) -> tuple[str, str, str]:
    proto, _, rest = endpoint.partition("/")
    host, _, port = rest.rpartition(":")
    return proto, host.strip("[]"), port


def is_loopback(endpoint: str) -> bool:
    _, host, _ = _host_port(endpoint)
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def credentials_file(endpoint: str) -> Path:
    _, host, port = _host_port(endpoint)
    host = "127.0.0.1" if host in ("0.0.0.0", "::", "localhost") else host
    return home() / "credentials" / f"{host.replace(':', '_')}_{port}.json"


def check_listen(endpoints: list[str], tls_cert: str | None, tls_key: str | None) -> None:
    """Refuse what would expose the vehicle without TLS, or ask for TLS without a key pair."""
    for ep in endpoints:
        proto = ep.partition("/")[0]
        if proto == "tls":
            if not (tls_cert and tls_key):
                raise SecurityError(f"{ep}: a TLS endpoint needs --tls-cert and --tls-key")
        elif not is_loopback(ep):
            raise SecurityError(f"{ep}: listening beyond loopback needs TLS: use "
                                f"tls/{ep.partition('/')[2]} with --tls-cert and --tls-key")


def create(vehicle: str, endpoints: list[str], tls_root_ca: str | None = None) -> Path:
    """New random credentials for a router on `endpoints`; the file's path."""
    creds = Credentials(
        vehicle=vehicle, endpoints=endpoints,
        service=Identity(user=SERVICE_USER, password=secrets.token_urlsafe(24)),
        monitor=Identity(user=MONITOR_USER, password=secrets.token_urlsafe(24)),
        tls_root_ca=tls_root_ca)
    path = credentials_file(endpoints[0])
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    old = os.umask(0o077)
    try:
        write_atomically(path, creds.model_dump_json(indent=1) + "\n")
        dictionary = path.with_suffix(".users")
        write_atomically(dictionary, f"{creds.service.user}:{creds.service.password}\n"
                                     f"{creds.monitor.user}:{creds.monitor.password}\n")
    finally:
        os.umask(old)
    os.chmod(path, 0o600)
    os.chmod(dictionary, 0o600)
    return path


def load(path: str | Path) -> Credentials:
    path = Path(path)
    try:
        return Credentials.model_validate_json(path.read_bytes())
    except OSError as exc:
        raise FileError(f"{path}: cannot read credentials: {exc.strerror}") from None
    except ValidationError as exc:
        raise FileError(f"{path}: {describe(exc)}") from None


def router_config(credentials_path: Path, tls_cert: str | None = None,
                  tls_key: str | None = None) -> dict[str, Any]:
    """The Zenoh config a router adds: who may join, and what each may do."""
    creds = load(credentials_path)
    conf: dict[str, Any] = {
        "transport": {"auth": {"usrpwd": {
            "user": "router", "password": secrets.token_urlsafe(24),
            "dictionary_file": str(credentials_path.with_suffix(".users"))}}},
        "access_control": {
            "enabled": True,
            "default_permission": "deny",
            "rules": [
                {"id": "all", "messages": ALL, "flows": ["ingress", "egress"],
                 "permission": "allow", "key_exprs": KEYS},
                {"id": "watch-in", "messages": WATCH_IN, "flows": ["ingress"],
                 "permission": "allow", "key_exprs": KEYS},
                {"id": "watch-out", "messages": WATCH_OUT, "flows": ["egress"],
                 "permission": "allow", "key_exprs": KEYS},
            ],
            "subjects": [{"id": "vehicle", "usernames": [creds.service.user]},
                         {"id": "monitor", "usernames": [creds.monitor.user]}],
            "policies": [{"rules": ["all"], "subjects": ["vehicle"]},
                         {"rules": ["watch-in", "watch-out"], "subjects": ["monitor"]}],
        },
    }
    if tls_cert and tls_key:
        conf["transport"]["link"] = {"tls": {"listen_certificate": tls_cert,
                                             "listen_private_key": tls_key}}
    return conf


def client_config(identity: Identity, tls_root_ca: str | None = None) -> dict[str, Any]:
    conf: dict[str, Any] = {"transport": {"auth": {"usrpwd": {
        "user": identity.user, "password": identity.password}}}}
    if tls_root_ca:
        conf["transport"]["link"] = {"tls": {"root_ca_certificate": tls_root_ca}}
    return conf
