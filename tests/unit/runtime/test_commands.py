"""The `auv` command line as parts: the framework's commands and those installed packages
add by entry point, the frontseats `auv run` may fly, and the one path by which a command
runs a service, which refuses bad input before anything starts."""

from __future__ import annotations

import argparse
import json
from importlib.metadata import EntryPoint

import pytest
from hypothesis import given
from hypothesis import strategies as st

from runtime import cli, commands
from runtime.commands import CommandError, parse_params, serve_service
from runtime.mission import cli as mission_cli
from schemas.files import FileError

# design 4.1 and the README's table: every one must stay
COMMANDS = {"run", "frontseat", "service", "launch", "monitor", "foxglove", "record",
            "replay", "topics", "schemas", "campaign"}


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_command_is_there_the_applications_found_by_entry_point():
    found = subcommands(cli.build_parser())
    assert set(found) == COMMANDS
    assert not {"run", "frontseat"} & set(cli.FRAMEWORK)  # the framework's own know no mission
    args = cli.build_parser().parse_args(["run", "--frontseat", "dune", "--speed", "max"])
    assert args.func is mission_cli.cmd_run and args.frontseat == "dune"


def test_a_command_that_cannot_be_had_is_left_out_with_one_line(monkeypatch, capsys):
    group = commands.GROUP
    eps = [EntryPoint("broken", "no_such_module:COMMAND", group),
           EntryPoint("service", "runtime.mission.cli:COMMAND", group),  # the framework's name
           EntryPoint("notone", "runtime.cli:main", group),
           EntryPoint("fine", "runtime.mission.cli:COMMAND", group)]
    monkeypatch.setattr(commands, "entry_points", lambda group: eps)
    assert list(commands.installed(set(cli.FRAMEWORK))) == ["fine"]
    lines = capsys.readouterr().err.splitlines()
    assert [line.split()[2] for line in lines] == ["broken", "service", "notone"]
    assert all(line.startswith("auv: command ") and "left out" in line for line in lines)


def test_the_frontseats_come_the_default_first_each_saying_how_it_flies():
    found = mission_cli.frontseats()
    assert list(found)[:1] == [mission_cli.DEFAULT_FRONTSEAT] and {"sim", "dune"} <= set(found)
    assert found["sim"].prepare(["run"]) is None and not found["sim"].real_time_only
    assert found["dune"].real_time_only and found["dune"].launch == "launch/dune.yaml"
    for f in found.values():
        assert f.help and "\n" not in f.help


def test_a_frontseat_that_cannot_be_had_is_left_out_with_one_line(monkeypatch, capsys):
    group = mission_cli.FRONTSEATS
    eps = [EntryPoint("broken", "no_such_module:FRONTSEAT", group),
           EntryPoint("sim", "sim_frontseat.cli:FRONTSEAT", group)]
    monkeypatch.setattr(mission_cli, "entry_points", lambda group: eps)
    mission_cli.frontseats.cache_clear()
    try:
        assert list(mission_cli.frontseats()) == ["sim"]
    finally:
        mission_cli.frontseats.cache_clear()
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("auv: frontseat broken ") and "left out" in line


def test_auv_run_help_names_each_frontseats_launch_file(capsys):
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default launch/default.yaml, or launch/dune.yaml with --frontseat dune)" in text
    assert "who flies the vehicle: our simulated frontseat (default), or LSTS DUNE's" in text


values = st.one_of(st.integers(-1000, 1000), st.booleans(), st.text("abc xyz", min_size=1))
keys = st.text("abcdefgh_", min_size=1, max_size=8)


@given(st.dictionaries(keys, values, max_size=4), st.dictionaries(keys, values, max_size=4))
def test_each_param_lays_over_the_json_params(base, over):
    given_params = [f"{k}={json.dumps(v)}" for k, v in over.items()]
    assert parse_params(json.dumps(base), given_params) == {**base, **over}


@pytest.mark.parametrize("params, param, wrong", [
    ("[1, 2]", None, "--params must be a JSON object"),
    (None, ["novalue"], "expected KEY=VALUE"),
    (None, ["=1"], "expected KEY=VALUE"),
])
def test_malformed_params_are_named(params, param, wrong):
    with pytest.raises(ValueError, match=wrong):
        parse_params(params, param)


def never(_cls):
    raise AssertionError("no bus is made for a refused service")


def test_the_one_path_refuses_before_anything_starts():
    with pytest.raises(CommandError, match="no service named 'no-such'") as refused:
        serve_service("no-such", {}, never, what="service no-such", vehicle="auv1")
    assert refused.value.status == 2
    with pytest.raises(CommandError, match=r"^ticker: params: period_s: .*greater than 0"):
        serve_service("tests.helpers.services:Ticker", {"period_s": -1}, never,
                      what="ticker: params", vehicle="auv1")


def test_bad_credentials_are_refused_in_one_line():
    def bus(_cls):
        raise FileError("creds.json: cannot read")

    with pytest.raises(CommandError, match=r"^creds\.json: cannot read$"):
        serve_service("tests.helpers.services:Ticker", {}, bus, what="ticker", vehicle="auv1")


@pytest.mark.parametrize("text", ["0", "65536", "http", "-1"])
def test_a_port_is_one(text):
    with pytest.raises(argparse.ArgumentTypeError):
        commands.port_arg(text)
