"""Finding services by name: `auv.services` entry points, or `package.module:Class`.

The runtime never imports a service itself; a third party adds one by declaring an entry
point in its own package.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from runtime.service import Service

GROUP = "auv.services"


class ServiceNotFound(Exception):
    pass


def available() -> dict[str, str]:
    """Entry point name -> `module:attr`, for every installed service."""
    return {ep.name: ep.value for ep in entry_points(group=GROUP)}


def load(spec: str) -> type[Service]:
    """The Service class named by an entry point name or by `package.module:Class`."""
    if ":" in spec:
        module_name, _, attr = spec.partition(":")
        try:
            obj = getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as exc:
            raise ServiceNotFound(f"cannot load {spec}: {exc}") from None
    else:
        matches = [ep for ep in entry_points(group=GROUP) if ep.name == spec]
        if not matches:
            names = ", ".join(sorted(available())) or "none installed"
            raise ServiceNotFound(f"no service named {spec!r} (available: {names})")
        obj = matches[0].load()
    if not (isinstance(obj, type) and issubclass(obj, Service)):
        raise ServiceNotFound(f"{spec} is not a Service class")
    return obj
