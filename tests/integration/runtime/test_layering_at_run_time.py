"""The layering rule of tests/unit/runtime/test_layering.py at run time: importing the
framework, in a fresh interpreter, loads no AUV message (a process, so not a unit test)."""

from __future__ import annotations

import subprocess
import sys

from tests.unit.runtime.test_layering import FRAMEWORK, REPO, auv_schema_modules


def test_importing_the_framework_loads_no_auv_message():
    """The same as the unit test's import walk, at run time, in a fresh interpreter."""
    code = ("import sys; import " + ", ".join(FRAMEWORK) +
            "; print('\\n'.join(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                         text=True, check=True).stdout.split()
    assert not set(out) & auv_schema_modules()
