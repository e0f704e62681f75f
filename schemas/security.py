"""The credentials file a launcher writes for its router: who may join, and as what.

The vehicle's services join as `vehicle` (everything on the vehicle's keys); a remote monitor
joins as `monitor`, which Zenoh's access control lets subscribe and query but never publish,
reply or declare a queryable. Both files are written with mode 0600: the full one, and beside
it a monitor-only one (no `service` identity) to hand to an operator on another host.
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
        None, description="the vehicle's own services: full access; absent in a monitor's file")
    monitor: Identity = Field(description="observers: subscribe and query only")
    tls_root_ca: str | None = Field(None, description="CA certificate clients check TLS with")


class TlsFiles(Model):
    """The router's TLS: its certificate and key, and the CA that signed the certificate
    (clients check the router against it; Zenoh's TLS refuses a CA certificate used as the
    router's own)."""

    cert: str = Field(description="PEM certificate the router presents")
    key: str = Field(description="PEM private key of that certificate")
    ca: str | None = Field(None, description="PEM certificate of the CA that signed it")
