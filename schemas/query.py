"""The error reply every queryable gives when it cannot answer."""

from __future__ import annotations

from pydantic import Field

from schemas.base import Message


class QueryError(Message):
    """A reason code (e.g. invalid_request, no_path, shutting_down) and a sentence."""

    reason: str = Field(max_length=64)
    detail: str = Field(default="", max_length=2000)
