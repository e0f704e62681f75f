"""The credentials file a launcher writes for its router: who may join, and as what.

Each of the vehicle's services joins as its own user, which the router lets publish only the
topics it writes and serve only its own queries; the operator's tools join as `operator`
(everything on the vehicle's keys); a remote monitor joins as `monitor`, which Zenoh's access
control lets subscribe and query caches but never publish, reply or declare a queryable. All
files have mode 0600: the full one, one per service holding only its identity, and a
monitor-only one (no `service` identity) to hand to an operator on another host.
"""

from __future__ import annotations

from pydantic import Field

from schemas.base import Model


class Identity(Model):
    user: str = Field(min_length=1, max_length=64)
    password: str = Field(min_length=16, max_length=256)


class Credentials(Model):
    vehicle: str
    endpoints: list[str] = Field(min_length=1, description="where the router listens")
    service: Identity | None = Field(
        None, description="the identity a service or tool joins with: in the launcher's file "
        "the operator's (full access); in a service's own file, that service's alone; absent "
        "in a monitor's file")
    services: dict[str, Identity] = Field(
        default_factory=dict, description="each service's own identity, by instance name: the "
        "router lets it publish only what it writes (the launcher's file only)")
    monitor: Identity = Field(description="observers: subscribe and query only")
    tls_root_ca: str | None = Field(None, description="CA certificate clients check TLS with")


class TlsFiles(Model):
    """The router's TLS: its certificate and key, and the CA that signed the certificate
    (clients check the router against it; Zenoh's TLS refuses a CA certificate used as the
    router's own)."""

    cert: str = Field(description="PEM certificate the router presents")
    key: str = Field(description="PEM private key of that certificate")
    ca: str | None = Field(None, description="PEM certificate of the CA that signed it")
