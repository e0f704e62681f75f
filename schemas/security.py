"""The credentials file a launcher writes for its router: who may join, and as what.

The vehicle's services join as `vehicle` (everything on the vehicle's keys); a remote monitor
joins as `monitor`, which Zenoh's access control lets subscribe and query but never publish,
reply or declare a queryable. The file is written with mode 0600.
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
    service: Identity = Field(description="the vehicle's own services: full access")
    monitor: Identity = Field(description="observers: subscribe and query only")
    tls_root_ca: str | None = Field(None, description="CA certificate clients check TLS with")
