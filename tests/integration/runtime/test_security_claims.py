"""A claim of an endpoint that a killed launcher left behind, with real processes in the
groups it noted (the rest of the credentials files are tests/unit/runtime/test_security.py,
which start none)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from runtime import security


@pytest.fixture
def home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("AUV_HOME", str(tmp_path / "auv"))
    return tmp_path / "auv"


def test_the_next_claim_ends_what_a_killed_launcher_left(home: Path):
    """A launcher killed outright leaves its services' groups and its passwords; the next
    claim of the endpoint ends the one and removes the other, and spares a stranger."""
    endpoint = "tcp/127.0.0.1:9"
    dead = security.Claim(endpoint)
    path = security.create(dead, "auv1", [endpoint], services=["planner", "detector"])
    sleep = [sys.executable, "-c", "import time; time.sleep(60)"]
    ours = subprocess.Popen(sleep, start_new_session=True, env={
        **os.environ, "AUV_CREDENTIALS": str(security.service_file(path, "planner"))})
    # a stranger, though it runs the same command (another launcher's service, say)
    stranger = subprocess.Popen(sleep, start_new_session=True, env={
        **os.environ, "AUV_CREDENTIALS": str(path.with_name("127.0.0.1_99.svc-planner.json"))})
    try:
        dead.note_group(ours.pid)
        dead.note_group(stranger.pid)  # a number reused by someone else's process
        os.close(dead._fd)  # the launcher dies: the lock goes, the files stay
        dead._fd = None
        left = security.secret_files(path)
        assert len(left) == 5 and all(f.exists() for f in left)
        nxt = security.Claim(endpoint)
        assert nxt.leftovers["processes"] == [ours.pid]
        assert sorted(nxt.leftovers["files"]) == sorted(str(f) for f in left)
        assert ours.wait(timeout=5) == -signal.SIGKILL
        assert stranger.poll() is None
        assert not any(f.exists() for f in left)
        nxt.release()
    finally:
        for p in (ours, stranger):
            p.kill()
            p.wait()
