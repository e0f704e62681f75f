"""Authentication and access control for the routers `auv run` and `auv launch` open.

Every client proves who it is with a Zenoh user and password. As SROS2 gives each ROS 2 node
its own permissions, each service of the launch file joins as its own user, and the router's
access control, made from what the service's class declares, lets it publish only the topics
it writes (and its own health, log and compute records), serve only its own queries, and
query only what it reads. The operator's tools join as `operator`, with the run of `auv/**`;
a monitor only subscribes, watches liveliness and asks publishers for their cached samples.
The credentials live in files of mode 0600 under ~/.auv (or $AUV_HOME), named after the
router's endpoint: the full one (where a monitor on the same machine finds them), one per
service with its identity alone (handed to it by the launcher), and a monitor-only one for an
operator elsewhere. Listening beyond loopback needs TLS.
"""

from __future__ import annotations

import fcntl
import ipaddress
import json
import os
import secrets
import signal
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from runtime.files import write_atomically
from schemas.files import FileError, load_json
from schemas.security import Credentials, Identity, TlsFiles

SERVICE_USER = "operator"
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


def service_file(credentials: Path, name: str) -> Path:
    """The file beside a full credentials file that holds one service's identity alone."""
    return credentials.with_name(f"{credentials.stem}.svc-{name}.json")


def secret_files(credentials: Path) -> list[Path]:
    """Every file holding a password of one router: the full credentials, the monitor's
    copy, the router's user dictionary, and each service's own file."""
    return [credentials, monitor_file(credentials), credentials.with_suffix(".users"),
            *sorted(credentials.parent.glob(f"{credentials.stem}.svc-*.json"))]


@dataclass(frozen=True)
class Access:
    """What one service may send, as key expressions: what it publishes (`put`), the queries
    it serves, the queries it asks, and its liveliness tokens."""

    publishes: tuple[str, ...] = ()
    serves: tuple[str, ...] = ()
    asks: tuple[str, ...] = ()
    tokens: tuple[str, ...] = ()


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


def group_members(pgid: int, environ: bytes | None = None) -> list[int]:
    """The live processes of process group `pgid`; with `environ`, only those whose
    environment holds it (zombies are dead: never listed)."""
    return live_processes(pgid=pgid, environ=environ)


def live_processes(pgid: int | None = None, environ: bytes | None = None) -> list[int]:
    """The live processes (zombies are dead: never listed), of process group `pgid` if given,
    whose environment holds `environ` if given."""
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            stat = (proc / "stat").read_text()
            fields = stat[stat.rindex(")") + 2:].split()
            if fields[0] == "Z" or (pgid is not None and int(fields[2]) != pgid):
                continue
            if environ is not None and environ not in (proc / "environ").read_bytes():
                continue
        except (OSError, ValueError):
            continue
        found.append(int(proc.name))
    return found


class Claim:
    """This process's hold on the credentials of an endpoint, for as long as its router
    lives: an exclusive lock beside the files, which the system drops if the process dies, so
    a second launcher never overwrites (or deletes) the files of a router that is running.

    Beside the lock, the process groups of the services it runs: a launcher killed outright
    cannot stop them, so the next claim of the endpoint ends whatever of them is left, and
    removes the dead router's passwords (`leftovers` says what it found)."""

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
        self._groups_file = self.path.with_suffix(".groups")
        self._groups: set[int] = set()
        self.leftovers = self._clean_up()

    def _clean_up(self) -> dict[str, list]:
        """End what a dead launcher of this endpoint left: processes, and secret files."""
        killed: list[int] = []
        try:
            old = json.loads(self._groups_file.read_text())
        except (OSError, ValueError):
            old = []
        # Only processes started for this endpoint: the launcher hands each service (and so
        # its workers) a credentials file of this endpoint's. A group number reused since by
        # anything else is left alone.
        mark = f"AUV_CREDENTIALS={self.path.with_suffix('')}.".encode()
        for pgid in old if isinstance(old, list) else []:
            for pid in group_members(int(pgid), environ=mark):
                try:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                except ProcessLookupError:
                    pass
        files = [str(f) for f in secret_files(self.path) if f.exists()]
        self.forget()
        self._groups_file.unlink(missing_ok=True)
        return {"processes": killed, "files": files}

    def note_group(self, pgid: int) -> None:
        """A service's process group, to be ended by the next claim if this process dies."""
        self._groups.add(pgid)
        write_atomically(self._groups_file, json.dumps(sorted(self._groups)) + "\n")

    def forget_group(self, pgid: int) -> None:
        self._groups.discard(pgid)
        write_atomically(self._groups_file, json.dumps(sorted(self._groups)) + "\n")

    def forget(self) -> None:
        """Remove the credentials, keeping the claim."""
        for file in secret_files(self.path):
            file.unlink(missing_ok=True)

    def release(self) -> None:
        """Remove the credentials, then let go: the passwords die with the router."""
        if self._fd is None:
            return
        self.forget()
        self._groups_file.unlink(missing_ok=True)
        os.close(self._fd)
        self._fd = None


def _new(user: str) -> Identity:
    return Identity(user=user, password=secrets.token_urlsafe(24))


def create(claim: Claim, vehicle: str, endpoints: list[str],
           tls_root_ca: str | None = None, services: list[str] = ()) -> Path:
    """New random credentials for a router on `endpoints`, in the files `claim` holds: the
    operator's, the monitor's, and one identity of its own for each of `services`."""
    creds = Credentials(
        vehicle=vehicle, endpoints=endpoints, service=_new(SERVICE_USER),
        services={name: _new(f"svc-{name}") for name in services},
        monitor=_new(MONITOR_USER), tls_root_ca=tls_root_ca)
    assert creds.service is not None
    users = [creds.service, creds.monitor, *creds.services.values()]
    files = [
        (claim.path, creds.model_dump_json(indent=1)),
        (monitor_file(claim.path), creds.model_copy(update={"service": None, "services": {}})
         .model_dump_json(indent=1, exclude_none=True)),
        (claim.path.with_suffix(".users"), "\n".join(f"{u.user}:{u.password}" for u in users)),
        *((service_file(claim.path, name), creds.model_copy(
            update={"service": own, "services": {}}).model_dump_json(indent=1))
          for name, own in creds.services.items()),
    ]
    old = os.umask(0o077)
    try:
        for file, text in files:
            write_atomically(file, text + "\n")
            os.chmod(file, 0o600)
    except OSError:
        claim.forget()  # no half-written secrets left behind
        raise
    finally:
        os.umask(old)
    return claim.path


def load(path: str | Path) -> Credentials:
    return load_json(Credentials, path)


def _history(key: str) -> str:
    """Where an advanced publisher of `key` keeps its cache and announces itself."""
    return f"{key}/@adv/**"


def router_config(credentials_path: Path, tls: TlsFiles | None = None,
                  access: dict[str, Access] | None = None) -> dict[str, Any]:
    """The Zenoh config a router adds: who may join, and what each may do. `access`: what
    each service of the credentials may send (a service without an entry sends nothing)."""
    creds = load(credentials_path)
    if creds.service is None:
        raise SecurityError(f"{credentials_path}: a monitor's credentials cannot open a router")
    rules: list[dict[str, Any]] = [
        {"id": "all", "messages": ALL, "flows": ["ingress", "egress"],
         "permission": "allow", "key_exprs": KEYS},
        {"id": "watch-in", "messages": WATCH_IN, "flows": ["ingress"],
         "permission": "allow", "key_exprs": KEYS},
        {"id": "watch-history", "messages": WATCH_HISTORY, "flows": ["ingress"],
         "permission": "allow", "key_exprs": HISTORY},
        {"id": "watch-out", "messages": WATCH_OUT, "flows": ["egress"],
         "permission": "allow", "key_exprs": KEYS},
    ]
    subjects = [{"id": "operator", "usernames": [creds.service.user]},
                {"id": "monitor", "usernames": [creds.monitor.user]}]
    policies = [{"rules": ["all"], "subjects": ["operator"]},
                {"rules": ["watch-in", "watch-history", "watch-out"], "subjects": ["monitor"]}]
    for name, own in creds.services.items():
        a = (access or {}).get(name, Access())
        # What it may send; it may hear anything on the vehicle's keys (egress), as it
        # subscribes, queries caches and watches liveliness anywhere (watch-in/-history).
        mine = [
            (f"{name}-put", ["put"], a.publishes),
            (f"{name}-serve", ["declare_queryable"],
             (*a.serves, *(_history(k) for k in a.publishes))),
            # A publisher's cache answers a late subscriber with its samples, keys and all.
            (f"{name}-reply", ["reply"],
             (*a.serves, *a.publishes, *(_history(k) for k in a.publishes))),
            (f"{name}-ask", ["query"], a.asks),
            (f"{name}-token", ["liveliness_token"], (*a.tokens, *HISTORY)),
        ]
        ids = []
        for rule_id, messages, keys in mine:
            if keys:
                rules.append({"id": rule_id, "messages": messages, "flows": ["ingress"],
                              "permission": "allow", "key_exprs": sorted(set(keys))})
                ids.append(rule_id)
        rules.append({"id": f"{name}-hear", "messages": ALL, "flows": ["egress"],
                      "permission": "allow", "key_exprs": KEYS})
        subjects.append({"id": name, "usernames": [own.user]})
        policies.append({"rules": ["watch-in", "watch-history", f"{name}-hear", *ids],
                         "subjects": [name]})
    conf: dict[str, Any] = {
        "transport": {"auth": {"usrpwd": {
            "user": "router", "password": secrets.token_urlsafe(24),
            "dictionary_file": str(credentials_path.with_suffix(".users"))}}},
        "access_control": {"enabled": True, "default_permission": "deny", "rules": rules,
                           "subjects": subjects, "policies": policies},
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
