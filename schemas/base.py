"""Base models: strict files and versioned bus messages.

Every file and message of the project is a pydantic model that refuses unknown fields and
non-finite numbers; a bus message also carries the version of its schema.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict

# The field whose failure the decoder counts as "unknown schema version", apart from other
# invalid payloads.
VERSION_FIELD = "schema_version"


class Model(BaseModel):
    """A strict model: unknown fields, NaN and infinities are refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True)


class Message(Model):
    """A message on the bus.

    To change a message incompatibly, redeclare `schema_version` in that class with the next
    number (`schema_version: Literal[2] = 2`); peers that still send the old version are then
    rejected and counted, not misread.
    """

    schema_version: Literal[1] = 1

    # Set on each subclass; names the schema in the Zenoh encoding, e.g. "auv.NavState/1".
    SCHEMA: ClassVar[str] = "auv.Message/1"

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        super().__pydantic_init_subclass__(**kwargs)
        cls.SCHEMA = f"auv.{cls.__name__}/{cls.expected_version()}"

    @classmethod
    def expected_version(cls) -> int:
        return int(cls.model_fields["schema_version"].default)
