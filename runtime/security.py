"""Authentication and access control for the routers `auv run` and `auv launch` open.

Every client proves who it is with a Zenoh user and password; the router's access control
gives the vehicle's services the run of `auv/**`, and a monitor only what it needs to watch:
to subscribe, watch liveliness and ask publishers for their cached samples, never to publish,
query a service, reply or declare a queryable. The credentials live in a file of mode 0600
under ~/.auv (or $AUV_HOME), named after the router's endpoint, where a monitor on the same
machine finds them; a second file beside it holds only the monitor's identity, for an
operator elsewhere. Listening beyond loopback needs TLS.
"""

from __future__ import annotations

import fcntl
import ipaddress
import os
import secrets
from pathlib import Path
from typing import Any

from runtime.files import write_atomically
from schemas.files import FileError, load_json
from schemas.security import Credentials, Identity, TlsFiles

SERVICE_USER = "vehicle"
MONITOR_USER = "monitor"
# Advanced publishers (retained topics) keep their cache under verbatim `@adv` chunks,
# which `**` does not match.
HISTORY = ["auv/**/@adv/**", "@adv/**"]
KEYS = ["auv/**", *HISTORY]
ALL = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
       "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]
# A monitor subscribes and watches liveliness anywhere, but queries only the publishers'
# caches (what a late subscriber asks for): a query to a service, e.g. a plan, is a command.
WATCH_IN = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]
WATCH_HISTORY = ["query"]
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


def monitor_file(credentials: Path) -> Path:
    """The monitor-only copy beside a full credentials file."""
    return credentials.with_name(credentials.stem + ".monitor.json")


def secret_files(credentials: Path) -> tuple[Path, Path, Path]:
    """Every file holding a password of one router: the full credentials, the monitor's
    copy, and the router's user dictionary."""
    return credentials, monitor_file(credentials), credentials.with_suffix(".users")


def identity(creds: Credentials, role: str, path: str | Path) -> Identity:
    """The identity `role` (service or monitor) joins with, from a credentials file."""
    if role == "monitor":
        return creds.monitor
    if creds.service is None:
        raise FileError(f"{path}: a monitor's credentials: they cannot run a service")
    return creds.service


def check_listen(endpoints: list[str], tls: TlsFiles | None) -> None:
    """Refuse what would expose the vehicle without TLS, or ask for TLS without a key pair."""
    if tls is not None:
        for flag, file in (("--tls-cert", tls.cert), ("--tls-key", tls.key), ("--tls-ca", tls.ca)):
            if file is not None and not Path(file).is_file():
                raise SecurityError(f"{flag} {file}: no such file")
    plain = [ep for ep in endpoints if not ep.startswith("tls/") and is_loopback(ep)]
    if tls is not None and tls.ca is None and not plain:
        raise SecurityError("the vehicle's own processes would join over TLS too: give "
                            "--tls-ca, or add a plain loopback --listen")
    for ep in endpoints:
        proto = ep.partition("/")[0]
        if proto == "tls":
            if tls is None:
                raise SecurityError(f"{ep}: a TLS endpoint needs --tls-cert and --tls-key")
        elif not is_loopback(ep):
            raise SecurityError(f"{ep}: listening beyond loopback needs TLS: use "
                                f"tls/{ep.partition('/')[2]} with --tls-cert and --tls-key")


class Claim:
    """This process's hold on the credentials of an endpoint, for as long as its router
    lives: an exclusive lock beside the files, which the system drops if the process dies, so
    a second launcher never overwrites (or deletes) the files of a router that is running."""

    def __init__(self, endpoint: str) -> None:
        self.path = credentials_file(endpoint)
        self.path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        os.chmod(self.path.parent, 0o700)
        self._fd: int | None = os.open(self.path.with_suffix(".lock"),
                                       os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._fd)
            self._fd = None
            raise SecurityError(f"{endpoint}: a router already listens there (its "
                                f"credentials: {self.path})") from None

    def forget(self) -> None:
        """Remove the credentials, keeping the claim."""
        for file in secret_files(self.path):
            file.unlink(missing_ok=True)

    def release(self) -> None:
        """Remove the credentials, then let go: the passwords die with the router."""
        if self._fd is None:
            return
        self.forget()
        os.close(self._fd)
        self._fd = None


def create(claim: Claim, vehicle: str, endpoints: list[str],
           tls_root_ca: str | None = None) -> Path:
    """New random credentials for a router on `endpoints`, in the files `claim` holds."""
    creds = Credentials(
        vehicle=vehicle, endpoints=endpoints,
        service=Identity(user=SERVICE_USER, password=secrets.token_urlsafe(24)),
        monitor=Identity(user=MONITOR_USER, password=secrets.token_urlsafe(24)),
        tls_root_ca=tls_root_ca)
    assert creds.service is not None
    texts = (
        creds.model_dump_json(indent=1) + "\n",
        creds.model_copy(update={"service": None}).model_dump_json(
            indent=1, exclude_none=True) + "\n",
        f"{creds.service.user}:{creds.service.password}\n"
        f"{creds.monitor.user}:{creds.monitor.password}\n",
    )
    old = os.umask(0o077)
    try:
        for file, text in zip(secret_files(claim.path), texts, strict=True):
            write_atomically(file, text)
            os.chmod(file, 0o600)
    except OSError:
        claim.forget()  # no half-written secrets left behind
        raise
    finally:
        os.umask(old)
    return claim.path


def load(path: str | Path) -> Credentials:
    return load_json(Credentials, path)


def router_config(credentials_path: Path, tls: TlsFiles | None = None) -> dict[str, Any]:
    """The Zenoh config a router adds: who may join, and what each may do."""
    creds = load(credentials_path)
    if creds.service is None:
        raise SecurityError(f"{credentials_path}: a monitor's credentials cannot open a router")
    conf: dict[str, Any] = {
        "transport": {"auth": {"usrpwd": {
            "user": "router", "password": secrets.token_urlsafe(24),
            "dictionary_file": str(secret_files(credentials_path)[2])}}},
        "access_control": {
            "enabled": True,
            "default_permission": "deny",
            "rules": [
                {"id": "all", "messages": ALL, "flows": ["ingress", "egress"],
                 "permission": "allow", "key_exprs": KEYS},
                {"id": "watch-in", "messages": WATCH_IN, "flows": ["ingress"],
                 "permission": "allow", "key_exprs": KEYS},
                {"id": "watch-history", "messages": WATCH_HISTORY, "flows": ["ingress"],
                 "permission": "allow", "key_exprs": HISTORY},
                {"id": "watch-out", "messages": WATCH_OUT, "flows": ["egress"],
                 "permission": "allow", "key_exprs": KEYS},
            ],
            "subjects": [{"id": "vehicle", "usernames": [creds.service.user]},
                         {"id": "monitor", "usernames": [creds.monitor.user]}],
            "policies": [{"rules": ["all"], "subjects": ["vehicle"]},
                         {"rules": ["watch-in", "watch-history", "watch-out"],
                          "subjects": ["monitor"]}],
        },
    }
    if tls is not None:
        conf["transport"]["link"] = {"tls": {"listen_certificate": tls.cert,
                                             "listen_private_key": tls.key}}
    return conf


def tls_client_config(tls_root_ca: str) -> dict[str, Any]:
    return {"transport": {"link": {"tls": {"root_ca_certificate": tls_root_ca}}}}


def client_config(identity: Identity, tls_root_ca: str | None = None) -> dict[str, Any]:
    conf = tls_client_config(tls_root_ca) if tls_root_ca else {"transport": {}}
    conf["transport"]["auth"] = {"usrpwd": {"user": identity.user,
                                            "password": identity.password}}
    return conf
