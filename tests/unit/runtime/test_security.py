"""Credentials files and listen checks, without a router (the ACL itself is tested for real in
tests/integration/test_monitor.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from runtime import security
from schemas.security import TlsFiles


@pytest.fixture
def home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("AUV_HOME", str(tmp_path / "auv"))
    return tmp_path / "auv"


def test_credentials_are_private_and_the_monitor_file_holds_only_the_monitor(home: Path):
    claim = security.Claim("tcp/127.0.0.1:1")
    path = security.create(claim, "auv1", ["tcp/127.0.0.1:1"])
    assert path.parent == home / "credentials"
    assert oct(path.parent.stat().st_mode & 0o777) == "0o700"
    for f in security.secret_files(path):
        assert oct(f.stat().st_mode & 0o777) == "0o600", f
    full = security.load(path)
    watcher = security.load(security.monitor_file(path))
    assert watcher.service is None and watcher.monitor == full.monitor
    assert full.service is not None and full.service.password != full.monitor.password
    with pytest.raises(security.FileError, match="cannot run a service"):
        security.identity(watcher, "service", "f")
    users = path.with_suffix(".users").read_text()
    assert f"{full.service.user}:{full.service.password}" in users
    claim.release()
    assert not any(f.exists() for f in security.secret_files(path))
    assert [f.name for f in path.parent.iterdir() if f.name.endswith(".tmp")] == []


def test_a_live_routers_credentials_are_never_overwritten(home: Path):
    endpoint = "tcp/127.0.0.1:7447"
    first = security.Claim(endpoint)
    path = security.create(first, "auv1", [endpoint])
    before = [f.read_bytes() for f in security.secret_files(path)]
    # However it is spelt, the same endpoint is the same files, and they are taken.
    for same in (endpoint, "tcp/localhost:7447", "tcp/0.0.0.0:7447", "tls/127.0.0.1:7447"):
        with pytest.raises(security.SecurityError, match="already listens"):
            security.Claim(same)
    assert [f.read_bytes() for f in security.secret_files(path)] == before
    first.release()
    # Let go (or its process died): a new router may take the endpoint, with new passwords.
    second = security.Claim(endpoint)
    again = security.create(second, "auv1", [endpoint])
    assert again == path and again.read_bytes() != before[0]
    assert json.loads(again.read_text())["endpoints"] == [endpoint]
    second.release()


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


def test_each_service_file_holds_its_own_identity_alone(home: Path):
    claim = security.Claim("tcp/127.0.0.1:2")
    path = security.create(claim, "auv1", ["tcp/127.0.0.1:2"], services=["follower", "run"])
    full = security.load(path)
    assert set(full.services) == {"follower", "run"}
    users = path.with_suffix(".users").read_text().split()
    for name, own in full.services.items():
        mine = security.load(security.service_file(path, name))
        assert mine.service == own and mine.services == {}
        assert mine.service != full.service  # never the operator's
        assert f"{own.user}:{own.password}" in users
    assert len({u.partition(":")[0] for u in users}) == 4  # operator, monitor, two services
    claim.release()
    assert list(path.parent.glob("*.json")) == []
