"""Why a payload is refused: garbage, another schema, an unknown version, invalid."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from runtime.codec import (
    GARBAGE,
    INVALID,
    UNKNOWN_VERSION,
    WRONG_SCHEMA,
    Rejected,
    decode,
    encode,
    encoding_of,
)
from schemas.nav import NavState, Setpoint
from tests.helpers.examples import example


def reason(payload: bytes, encoding: str | None = None) -> str:
    with pytest.raises(Rejected) as err:
        decode(NavState, payload, encoding)
    return err.value.reason


def test_reasons():
    nav = encode(example(NavState))
    assert decode(NavState, nav, encoding_of(NavState)) == example(NavState)
    assert reason(b"\x00\x01\x02") == GARBAGE
    assert reason(b"{not json") == GARBAGE
    assert reason(encode(example(Setpoint))) == INVALID
    assert reason(encode(example(Setpoint)), encoding_of(Setpoint)) == WRONG_SCHEMA
    assert reason(nav.replace(b'"schema_version":1', b'"schema_version":3')) == UNKNOWN_VERSION
    assert reason(nav, "application/json;auv.NavState/2") == UNKNOWN_VERSION
    assert reason(nav.replace(b'"depth_m":10.1', b'"depth_m":NaN')) == INVALID


@given(st.binary(max_size=300))
def test_any_bytes_decode_or_are_rejected_never_crash(data):
    try:
        decode(NavState, data, None)
    except Rejected as exc:
        assert exc.reason in {GARBAGE, INVALID, UNKNOWN_VERSION}
