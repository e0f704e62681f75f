"""Finding services: a service whose optional dependencies are missing is told apart from
one that is not there, and named with the extra that installs them."""

from __future__ import annotations

import sys
from importlib.metadata import distribution

import pytest
from hypothesis import given
from hypothesis import strategies as st

from runtime import plugins

OURS = distribution("auv-backseat")


class Metadata:
    """A distribution's requirements, as importlib.metadata gives them."""

    def __init__(self, requires: list[str]) -> None:
        self.requires = requires


def test_our_extras_are_found_by_the_modules_they_install():
    assert plugins.extra_providing(OURS, "imcpy") == "dune"
    assert plugins.extra_providing(OURS, "imcpy.sub") == "dune"  # the top level counts
    assert plugins.extra_providing(OURS, "open3d") == "bench"
    assert plugins.extra_providing(OURS, "numpy") is None  # a base dependency, no extra
    assert plugins.extra_providing(OURS, "no_such_thing") is None


@given(st.lists(st.text("abcdefgh0123", min_size=1, max_size=5), min_size=1, max_size=3),
       st.sampled_from("-_."), st.booleans())
def test_a_requirement_is_found_however_its_name_is_spelt(parts, sep, upper):
    name = sep.join(parts)
    dist = Metadata(["base>=1", f"{name.upper() if upper else name}>=1.0; extra == \"x\"",
                     "other; extra == 'y'"])
    assert plugins.extra_providing(dist, "_".join(parts)) == "x"
    assert plugins.extra_providing(dist, "_".join(parts) + "z") is None


def test_the_install_command_is_for_this_interpreter_and_names_the_extra():
    command = plugins.install_command(OURS, "dune")
    assert "-m pip install" in command and "[dune]'" in command
    assert command.startswith(plugins._shown(sys.executable))


def test_a_service_whose_extra_is_missing_is_refused_with_it(monkeypatch: pytest.MonkeyPatch):
    # None in sys.modules: the import fails as that of a module not installed does.
    monkeypatch.setitem(sys.modules, "imcpy", None)
    monkeypatch.delitem(sys.modules, "dune_frontseat.service", raising=False)
    for spec in ("dune", "dune_frontseat.service:DuneFrontseat"):
        with pytest.raises(plugins.MissingExtra, match=r"needs the `dune` extra \(imcpy is "
                                                        r"not installed\): .* -m pip install"):
            plugins.load(spec)


def test_a_module_that_is_not_there_is_no_missing_extra():
    with pytest.raises(plugins.ServiceNotFound) as refused:
        plugins.load("no_such_package.service:Thing")
    assert not isinstance(refused.value, plugins.MissingExtra)
    assert "No module named 'no_such_package'" in str(refused.value)
