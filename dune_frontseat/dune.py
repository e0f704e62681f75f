"""DUNE itself: where its source and build script are, building it once into a cache outside
the repository, its configuration for a mission, and whether this process may start it (it
broadcasts, so only inside a private network namespace).

The configuration is DUNE's simulated LAUV (`lauv-simulator-1`, profile Simulation) with one
change: its pitch (its depth loop's reference, and its dive from the surface) is limited so
that the vertical speed stays under the scenario's `max_vertical_speed` at the speed DUNE
really flies.
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import subprocess
from pathlib import Path

from schemas.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
BASE_CONFIG = "lauv-simulator-1"
PROFILE = "Simulation"
VEHICLE_ID = 0x00D1  # lauv-simulator-1's IMC address
BACKSEAT_PORT = 6006  # its Transports.TCP.Server/BackSeat
# DUNE flies faster than asked (1.79 m/s for 1.5 on its survey lanes, measured here): the
# pitch limit is sized for this much more. Its pitch loop overshoots its reference in turns
# (0.33 m/s climbing at 7.4 degrees and 1.5 m/s, measured): only this share of the limit is
# asked for.
SPEED_EXCESS = 1.25
VERTICAL_SHARE = 0.6
MIN_PITCH_DEG = 3.0


class DuneUnavailable(Exception):
    """DUNE cannot be built or started here; the message says why, in one line."""


def source_dir() -> Path:
    """The kept source and build script: $AUV_DUNE_SOURCE, else `../shared/dune` beside the
    repository."""
    given = os.environ.get("AUV_DUNE_SOURCE")
    return Path(given) if given else ROOT.parent / "shared" / "dune"


def cache_dir() -> Path:
    given = os.environ.get("AUV_DUNE_CACHE")
    return Path(given) if given else Path.home() / ".cache" / "auv" / "dune"


def binary(build: bool = True) -> Path:
    """DUNE's binary, built first when it is not there yet (minutes, once)."""
    built = cache_dir() / "build" / "dune"
    if built.exists() and os.access(built, os.X_OK):
        return built
    script = source_dir() / "build.sh"
    if not script.exists():
        raise DuneUnavailable(f"DUNE is not built ({built} is missing) and its build script "
                              f"is not at {script} (set AUV_DUNE_SOURCE)")
    if not build:
        raise DuneUnavailable(f"DUNE is not built: run {script} {cache_dir()}")
    done = subprocess.run(["bash", str(script), str(cache_dir())], capture_output=True,
                          text=True, check=False)
    if done.returncode != 0 or not built.exists():
        last = (done.stdout + done.stderr).strip().splitlines()[-1:] or ["no output"]
        raise DuneUnavailable(f"building DUNE failed (exit {done.returncode}): {last[0]}")
    return built


def in_private_network() -> bool:
    """Whether this process's network has nothing but loopback: DUNE may broadcast here.
    (Asked of the kernel for this process's namespace; /sys/class/net shows the mounter's.)"""
    try:
        names = {name for _, name in socket.if_nameindex()}
    except OSError:
        return False
    return names <= {"lo"}


def max_pitch_deg(scenario: Scenario) -> float:
    v = scenario.vehicle
    ratio = VERTICAL_SHARE * v.max_vertical_speed / (SPEED_EXCESS * v.speed)
    return max(math.degrees(math.asin(min(ratio, 1.0))), MIN_PITCH_DEG)


def write_config(scenario: Scenario, into: Path) -> tuple[Path, str]:
    """A configuration directory and name for `dune -d DIR -c NAME`: DUNE's own files (linked:
    it reads more of them than the configuration, its simulated bathymetry for one) and the
    simulated LAUV's configuration, its pitch limited for this scenario."""
    into.mkdir(parents=True, exist_ok=True)
    etc = cache_dir() / "src" / "etc"
    for entry in etc.iterdir():
        link = into / entry.name
        if not link.is_symlink() and not link.exists():
            link.symlink_to(entry)
    name = "auv-backseat"
    (into / f"{name}.ini").write_text(
        "# Written by auv-backseat's DUNE bridge for one mission.\n"
        f"[Require {BASE_CONFIG}.ini]\n\n"
        "[Control.AUV.Attitude]\n"
        f"Maximum Pitch Reference = {max_pitch_deg(scenario):.2f}\n"
        # It dives from the surface at a fixed pitch of its own (10 degrees): no steeper.
        f"Pitch Angle At Surface = {min(max_pitch_deg(scenario), 10.0):.2f}\n")
    return into, name


def instance(dune: Path, into: Path) -> Path:
    """The binary, copied for one mission: DUNE keeps its plan database and logs beside its
    binary (db/, log/), and two DUNEs on one database lock each other out."""
    into.mkdir(parents=True, exist_ok=True)
    own = into / dune.name
    shutil.copy2(dune, own)
    return own


def command(dune: Path, config_dir: Path, name: str) -> list[str]:
    return [str(dune), "-d", str(config_dir), "-c", name, "-p", PROFILE]
