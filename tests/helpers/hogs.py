"""Busy processes that load the machine, for tests that must hold on a busy host."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def cpu_hogs(n: int = 2) -> Iterator[list[subprocess.Popen]]:
    """`n` processes spinning in a loop, killed at the end whatever happens."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while 1: pass"]) for _ in range(n)]
    try:
        yield hogs
    finally:
        for h in hogs:
            h.kill()
        for h in hogs:
            h.wait()
