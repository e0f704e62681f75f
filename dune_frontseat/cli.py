"""LSTS DUNE as a frontseat of `auv run --frontseat dune` (the `auv.frontseats` entry point
`dune`): its launch file, real time only, and what must happen before the mission: DUNE
built (outside, as building may install packages), then this same command again inside a
private network namespace with only loopback up, as DUNE broadcasts on every interface.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys

from runtime.commands import CommandError

NETNS_MARK = "AUV_IN_DUNE_NETNS"  # set inside the namespace made for DUNE: never make another
WHO = "auv run --frontseat dune"


def rerun_in_private_network(argv: list[str]) -> int | None:
    """The status of `auv ARGV` run again inside a private network namespace, once DUNE is
    built; None when this process is already inside one. CommandError when it cannot be."""
    from dune_frontseat import dune

    if dune.in_private_network():
        return None
    if os.environ.get(NETNS_MARK):
        raise CommandError(f"{WHO}: the private network namespace made for DUNE still shows "
                           "other interfaces than loopback")
    try:
        dune.binary()
    except dune.DuneUnavailable as exc:
        raise CommandError(f"{WHO}: {exc}") from None
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        raise CommandError(f"{WHO}: needs unshare and ip (util-linux, iproute2) to give DUNE a "
                           "private network")
    inner = [sys.executable, "-m", "runtime", *argv]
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


class _Dune:
    """`auv run --frontseat dune`."""

    help = ("LSTS DUNE's simulated LAUV (built once, run in real time inside a private "
            "network namespace)")
    launch = "launch/dune.yaml"
    real_time_only = True

    def prepare(self, argv: list[str]) -> int | None:
        return rerun_in_private_network(argv)


FRONTSEAT = _Dune()
