"""Finding services by name: `auv.services` entry points, or `package.module:Class`.

The runtime never imports a service itself; a third party adds one by declaring an entry
point in its own package. A service whose optional dependencies are not installed is
refused with the pip command that installs them (its package's extra).
"""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from importlib.metadata import (
    Distribution,
    distribution,
    distributions,
    entry_points,
    packages_distributions,
)
from urllib.parse import unquote, urlparse

from runtime.service import Service

GROUP = "auv.services"


class ServiceNotFound(Exception):
    pass


class MissingExtra(ServiceNotFound):
    """The service is installed, but not the optional dependencies it imports."""


def available() -> dict[str, str]:
    """Entry point name -> `module:attr`, for every installed service."""
    return {ep.name: ep.value for ep in entry_points(group=GROUP)}


def load(spec: str) -> type[Service]:
    """The Service class named by an entry point name or by `package.module:Class`;
    ServiceNotFound (MissingExtra when an optional dependency is missing) when there is none."""
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
        try:
            obj = getattr(importlib.import_module(module_name), attr)
        except ModuleNotFoundError as exc:
            raise _not_loaded(spec, exc, _distribution_of(module_name)) from None
        except (ImportError, AttributeError) as exc:
            raise ServiceNotFound(f"cannot load {spec}: {exc}") from None
    else:
        matches = [ep for ep in entry_points(group=GROUP) if ep.name == spec]
        if not matches:
            names = ", ".join(sorted(available())) or "none installed"
            raise ServiceNotFound(f"no service named {spec!r} (available: {names})")
        try:
            obj = matches[0].load()
        except ModuleNotFoundError as exc:
            raise _not_loaded(f"service {spec}", exc, matches[0].dist) from None
    if not (isinstance(obj, type) and issubclass(obj, Service)):
        raise ServiceNotFound(f"{spec} is not a Service class")
    return obj


def _not_loaded(what: str, exc: ModuleNotFoundError, dist: Distribution | None
                ) -> ServiceNotFound:
    extra = extra_providing(dist, exc.name) if dist is not None and exc.name else None
    if extra is None:
        return ServiceNotFound(f"cannot load {what}: {exc}")
    assert dist is not None
    return MissingExtra(f"{what} needs the `{extra}` extra ({exc.name} is not installed): "
                        f"{install_command(dist, extra)}")


def extra_providing(dist: Distribution, module: str) -> str | None:
    """The extra of `dist` whose requirement installs `module` (a requirement counts when it
    is named as the module's top level is, as `imcpy` is)."""
    wanted = _normal(module.partition(".")[0])
    for line in dist.requires or []:
        name = re.match(r"[A-Za-z0-9._-]+", line)
        extra = re.search(r"""extra\s*==\s*["']([^"']+)["']""", line)
        if name and extra and _normal(name.group()) == wanted:
            return extra.group(1)
    return None


def install_command(dist: Distribution, extra: str) -> str:
    """The command that installs `extra` into this interpreter: from the source tree when
    the package is installed from one (editable), else from the index."""
    python, name = _shown(sys.executable), dist.metadata["Name"]
    # Run from the source tree, its own egg-info may be found first: pip's record of the
    # install is in the installed copy of the metadata.
    for found in distributions(name=name):
        url = json.loads(found.read_text("direct_url.json") or "{}")
        if url.get("dir_info", {}).get("editable") and url.get("url", "").startswith("file:"):
            tree = _shown(unquote(urlparse(url["url"]).path))
            return f"{python} -m pip install -e '{tree}[{extra}]'"
    return f"{python} -m pip install '{name}[{extra}]'"


def _shown(path: str) -> str:
    """A path as the user would type it from here: relative when it is below this directory."""
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


def _normal(name: str) -> str:
    return re.sub(r"[-_.]+", "_", name).lower()


def _distribution_of(module_name: str) -> Distribution | None:
    names = packages_distributions().get(module_name.partition(".")[0], [])
    return distribution(names[0]) if names else None
