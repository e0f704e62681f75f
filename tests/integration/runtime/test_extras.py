"""With every extra missing but the base install, each command that needs one ends in one
line that names the extra and how to install it, with a non-zero status, no traceback, and
before any work: DUNE is not built, no router opens, no run directory is made.

The extras are made missing for the command's process whether or not this environment has
them: a `sitecustomize` on its PYTHONPATH fails every import of their modules as Python fails
the import of a module that is not installed.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest

from tests.conftest import REPO, auv_command, child_env, free_port

pytestmark = pytest.mark.timeout(120)

TESTS_ONLY = {"dev"}  # pytest and the like: no command needs them


def extra_modules() -> dict[str, str]:
    """The top-level module each requirement of an extra installs (named as it is, as
    `imcpy` is), and its extra, for every extra a command could need."""
    found = {}
    for line in distribution("auv-backseat").requires or []:
        extra = re.search(r"""extra\s*==\s*["']([^"']+)["']""", line)
        name = re.match(r"[A-Za-z0-9._-]+", line)
        if extra and name and extra.group(1) not in TESTS_ONLY:
            found[re.sub(r"[-.]", "_", name.group()).lower()] = extra.group(1)
    return found


BLOCKER = '''
import sys

BLOCKED = {blocked!r}


class Missing:
    """As if these were not installed: their import fails as a missing module's does."""

    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None


sys.meta_path.insert(0, Missing())
'''


@pytest.fixture
def bare(tmp_path: Path) -> dict[str, str]:
    """The environment of a base install: the extras' modules fail to import, and DUNE, if
    built at all, is built from a script that only leaves a mark."""
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "sitecustomize.py").write_text(BLOCKER.format(blocked=sorted(extra_modules())))
    source = tmp_path / "dune-source"
    source.mkdir()
    (source / "build.sh").write_text(f"touch {tmp_path / 'dune-was-built'}\nexit 1\n")
    env = child_env()
    env["PYTHONPATH"] = f"{shim}{os.pathsep}{env['PYTHONPATH']}"
    env["AUV_DUNE_SOURCE"] = str(source)
    env["AUV_DUNE_CACHE"] = str(tmp_path / "dune-cache")
    return env


def run(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(auv_command(*args), cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=90)


def test_the_extras_are_really_missing_and_the_base_still_works(bare):
    assert {"imcpy": "dune"}.items() <= extra_modules().items()
    for module in extra_modules():
        res = subprocess.run([sys.executable, "-c", f"import {module}"], env=bare,
                             capture_output=True, text=True, timeout=60)
        assert res.returncode == 1
        assert f"ModuleNotFoundError: No module named '{module}'" in res.stderr
    for args in (["--help"], ["run", "--help"], ["service", "--list"]):
        res = run(bare, *args)
        assert res.returncode == 0, res.stderr
    assert "dune" in run(bare, "service", "--list").stdout


@pytest.mark.parametrize("command", [
    ["run", "--frontseat", "dune"],
    ["run", "--launch", "launch/dune.yaml"],
    ["service", "dune"],
    ["launch", "launch/dune.yaml"],
], ids=" ".join)
def test_a_command_that_needs_an_extra_says_which_in_one_line_before_any_work(
        bare, tmp_path: Path, command: list[str]):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    where = {"run": ["--listen", endpoint, "--report", str(tmp_path / "out" / "report.json")],
             "launch": ["--listen", endpoint], "service": ["--connect", endpoint]}
    res = run(bare, *command, *where[command[0]])
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    line = lines[0]
    assert line.startswith("auv: ")
    assert "needs the `dune` extra (imcpy is not installed)" in line
    assert re.search(r"-m pip install (-e )?'\S*\[dune\]'$", line), line
    assert res.stdout == ""
    assert not (tmp_path / "dune-was-built").exists()  # refused before DUNE's build
    assert not (tmp_path / "out").exists()  # and before the run made its directory
