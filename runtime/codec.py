"""Messages to bytes and back, with every failure named so that it can be counted.

A payload is the model's JSON; its Zenoh encoding is `application/json;auv.<Type>/<version>`.
"""

from __future__ import annotations

from typing import TypeVar

from pydantic import ValidationError

from schemas.base import VERSION_FIELD, Message

M = TypeVar("M", bound=Message)

JSON = "application/json"

# Why a payload was refused; these names appear in health records and logs.
GARBAGE = "garbage"  # not JSON at all
WRONG_SCHEMA = "wrong_schema"  # the encoding names another message type
UNKNOWN_VERSION = "unknown_version"  # the right type at a version we do not speak
INVALID = "invalid"  # JSON that does not validate as the topic's type
NOT_A_PUT = "delete"  # a Zenoh delete on a message topic: there is no message in it


class Rejected(Exception):
    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


def encoding_of(msg_type: type[Message]) -> str:
    return f"{JSON};{msg_type.SCHEMA}"


def encode(msg: Message) -> bytes:
    return msg.__pydantic_serializer__.to_json(msg)


def decode(msg_type: type[M], payload: bytes, encoding: str | None = None) -> M:
    """Validate a payload as `msg_type`, or raise Rejected with the reason."""
    if encoding and ";" in encoding:
        schema = encoding.split(";", 1)[1]
        if schema != msg_type.SCHEMA:
            name, _, version = schema.partition("/")
            want_name, _, want_version = msg_type.SCHEMA.partition("/")
            if name == want_name and version != want_version:
                raise Rejected(UNKNOWN_VERSION, f"{schema}, expected {msg_type.SCHEMA}")
            raise Rejected(WRONG_SCHEMA, f"{schema}, expected {msg_type.SCHEMA}")
    try:
        return msg_type.__pydantic_validator__.validate_json(payload)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
        kinds = {e["type"] for e in errors}
        if "json_invalid" in kinds or "json_type" in kinds:
            raise Rejected(GARBAGE, f"{len(payload)} bytes that are not a JSON object") from None
        version = next((e for e in errors if e["loc"] == (VERSION_FIELD,)), None)
        if version is not None and version["type"] != "missing":
            raise Rejected(
                UNKNOWN_VERSION,
                f"schema version {version.get('input')!r} of {msg_type.__name__}, "
                f"expected {msg_type.expected_version()}",
            ) from None
        first = errors[0]
        where = ".".join(str(p) for p in first["loc"]) or "(root)"
        more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
        raise Rejected(INVALID, f"{where}: {first['msg']}{more}") from None
