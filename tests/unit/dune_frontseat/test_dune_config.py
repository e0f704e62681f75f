"""DUNE's configuration for a mission: the pitch limit that keeps its vertical speed within the
scenario's, and the directory DUNE is pointed at (no DUNE here)."""

from __future__ import annotations

import math
import os
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from dune_frontseat import dune
from schemas.scenario import Scenario


@given(speed=st.floats(0.5, 3.0), share=st.floats(0.02, 0.9))
def test_the_pitch_limit_keeps_the_climb_within_the_limit_even_flying_faster_than_asked(
        speed, share):
    vz = share * speed  # a vertical limit below the speed, as a scenario must have
    scenario = Scenario.model_validate({"vehicle": {"speed": speed, "max_vertical_speed": vz}})
    pitch = math.radians(dune.max_pitch_deg(scenario))
    # At the speed DUNE is known to overshoot to, the climb at the limit is within the limit
    # (unless the limit is below the least pitch that still dives at all).
    climb = dune.SPEED_EXCESS * speed * math.sin(pitch)
    assert climb <= vz + 1e-9 or math.isclose(math.degrees(pitch), dune.MIN_PITCH_DEG)


def test_the_config_requires_the_lauv_simulator_and_links_dunes_own_files(tmp_path: Path,
                                                                           monkeypatch):
    cache = tmp_path / "cache"
    etc = cache / "src" / "etc"
    (etc / "simulation").mkdir(parents=True)
    (etc / f"{dune.BASE_CONFIG}.ini").write_text("[General]\n")
    monkeypatch.setenv("AUV_DUNE_CACHE", str(cache))
    scenario = Scenario.model_validate({})
    where, name = dune.write_config(scenario, tmp_path / "run" / "dune-etc")
    text = (where / f"{name}.ini").read_text()
    assert f"[Require {dune.BASE_CONFIG}.ini]" in text
    assert f"Maximum Pitch Reference = {dune.max_pitch_deg(scenario):.2f}" in text
    assert (where / "simulation").resolve() == (etc / "simulation").resolve()
    assert (where / f"{dune.BASE_CONFIG}.ini").read_text() == "[General]\n"
    # Written again for the next mission in the same place: no error, the same links.
    dune.write_config(scenario, where)
    cmd = dune.command(Path("/opt/dune/dune"), where, name)
    assert cmd[cmd.index("-d") + 1] == str(where) and cmd[cmd.index("-c") + 1] == name


def test_a_missing_build_script_is_said_in_one_line(tmp_path: Path, monkeypatch):
    monkeypatch.setenv("AUV_DUNE_CACHE", str(tmp_path / "nothing"))
    monkeypatch.setenv("AUV_DUNE_SOURCE", str(tmp_path / "nowhere"))
    try:
        dune.binary()
    except dune.DuneUnavailable as exc:
        assert "\n" not in str(exc) and "build script" in str(exc)
    else:
        raise AssertionError("no error")


def test_each_mission_runs_its_own_copy_so_that_its_database_and_logs_are_its_own(
        tmp_path: Path):
    built = tmp_path / "build" / "dune"
    built.parent.mkdir()
    built.write_bytes(b"\x7fELF pretend")
    built.chmod(0o755)
    a = dune.instance(built, tmp_path / "run-a" / "dune-bin")
    b = dune.instance(built, tmp_path / "run-b" / "dune-bin")
    assert a.parent != b.parent and a.read_bytes() == b.read_bytes() == built.read_bytes()
    assert os.access(a, os.X_OK) and os.access(b, os.X_OK)
