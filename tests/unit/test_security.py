"""Credentials files and listen checks, without a router (the ACL itself is tested for real in
tests/integration/test_monitor.py)."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest

from runtime import security
from schemas.security import TlsFiles


@pytest.fixture
def home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("AUV_HOME", str(tmp_path / "auv"))
    return tmp_path / "auv"


def files_of(path: Path) -> list[Path]:
    return [path, security.monitor_file(path), path.with_suffix(".users")]


def test_credentials_are_private_and_the_monitor_file_holds_only_the_monitor(home: Path):
    path = security.create("auv1", ["tcp/127.0.0.1:1"])
    assert path.parent == home / "credentials"
    assert oct(path.parent.stat().st_mode & 0o777) == "0o700"
    for f in files_of(path):
        assert oct(f.stat().st_mode & 0o777) == "0o600", f
    full = security.load(path)
    watcher = security.load(security.monitor_file(path))
    assert watcher.service is None and watcher.monitor == full.monitor
    assert full.service is not None and full.service.password != full.monitor.password
    with pytest.raises(security.FileError, match="cannot run a service"):
        security.identity(watcher, "service", "f")
    users = path.with_suffix(".users").read_text()
    assert f"{full.service.user}:{full.service.password}" in users
    security.forget(path)
    assert not any(f.exists() for f in files_of(path))


def test_a_live_routers_credentials_are_never_overwritten(home: Path):
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        endpoint = f"tcp/127.0.0.1:{listener.getsockname()[1]}"
        first = security.create("auv1", [endpoint])
        before = first.read_text()
        with pytest.raises(security.SecurityError, match="already listens"):
            security.create("auv1", [endpoint])
        assert first.read_text() == before
    # Nobody listens any more: the files are stale and a new router may take the endpoint.
    again = security.create("auv1", [endpoint])
    assert again == first and again.read_text() != before
    assert json.loads(again.read_text())["endpoints"] == [endpoint]


def test_listening_beyond_loopback_needs_tls(tmp_path: Path):
    cert, key, ca = (tmp_path / n for n in ("c.pem", "k.pem", "ca.pem"))
    for f in (cert, key, ca):
        f.write_text("-----BEGIN-----\n")
    tls = TlsFiles(cert=str(cert), key=str(key), ca=str(ca))
    security.check_listen(["tcp/127.0.0.1:7447", "tcp/[::1]:7448"], None)
    security.check_listen(["tcp/127.0.0.1:7447", "tls/0.0.0.0:7448"], tls)
    with pytest.raises(security.SecurityError, match="needs TLS"):
        security.check_listen(["tcp/0.0.0.0:7447"], None)
    with pytest.raises(security.SecurityError, match="--tls-cert"):
        security.check_listen(["tls/0.0.0.0:7447"], None)
    # Only TLS, and no CA for the vehicle's own processes to check the router with.
    with pytest.raises(security.SecurityError, match="--tls-ca"):
        security.check_listen(["tls/0.0.0.0:7447"], tls.model_copy(update={"ca": None}))
    with pytest.raises(security.SecurityError, match="no such file"):
        security.check_listen(["tls/0.0.0.0:7447"],
                              tls.model_copy(update={"key": str(tmp_path / "missing.pem")}))
