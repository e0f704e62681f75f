"""Numeric arrays inside models, carried as compact binary in JSON.

On the wire an array is `{"dtype": "<f4", "shape": [256, 3], "data": "<base64>"}`: the raw
little-endian bytes, about a third of the size of a JSON list of floats and far cheaper to
parse. Nested lists are accepted on input too, so clients in other languages can be simple.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from typing import Annotated, Any

import numpy as np
from pydantic import GetCoreSchemaHandler, GetJsonSchemaHandler
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import PydanticCustomError, core_schema

# A cap on what a peer can make us allocate with one message.
MAX_ELEMENTS = 50_000_000


class ArraySpec:
    """Validation and serialisation of one array field: its dtype and shape.

    `shape` holds an int for a fixed axis and None for a free one; its length is the number
    of dimensions. `finite` refuses NaN and infinities.
    """

    def __init__(self, dtype: str, shape: Sequence[int | None], finite: bool = True) -> None:
        self.dtype = np.dtype(dtype).newbyteorder("<")
        self.shape = tuple(shape)
        self.finite = finite

    # -- validation ----------------------------------------------------------------------

    def validate(self, value: Any) -> np.ndarray:
        if isinstance(value, np.ndarray):
            arr = value
        elif isinstance(value, dict):
            arr = self._from_wire(value)
        elif isinstance(value, (list, tuple)):
            try:
                arr = np.asarray(value, dtype=self.dtype)
            except (ValueError, TypeError) as exc:
                raise PydanticCustomError(
                    "array_type", "not a numeric array: {err}", {"err": str(exc)}
                ) from None
            if arr.size == 0:
                arr = arr.reshape(tuple(0 if n is None else n for n in self.shape))
        else:
            raise PydanticCustomError(
                "array_type", "expected an array, got {kind}", {"kind": type(value).__name__}
            )
        if arr.dtype.kind not in "biuf":
            raise PydanticCustomError(
                "array_type", "not a numeric array (dtype {dt})", {"dt": str(arr.dtype)}
            )
        self._check_shape(arr.shape)
        arr = np.ascontiguousarray(arr, dtype=self.dtype)
        if self.finite and arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise PydanticCustomError("array_finite", "array holds NaN or infinite values")
        return arr

    def _check_shape(self, shape: tuple[int, ...]) -> None:
        if len(shape) != len(self.shape) or any(
            want is not None and got != want for got, want in zip(shape, self.shape, strict=True)
        ):
            raise PydanticCustomError(
                "array_shape",
                "array shape {got} does not match {want}",
                {"got": list(shape), "want": [("N" if n is None else n) for n in self.shape]},
            )

    def _from_wire(self, value: dict[str, Any]) -> np.ndarray:
        if set(value) != {"dtype", "shape", "data"}:
            raise PydanticCustomError(
                "array_wire", "an array needs exactly the keys dtype, shape and data"
            )
        try:
            dtype = np.dtype(value["dtype"])
            shape = tuple(int(n) for n in value["shape"])
            raw = base64.b64decode(value["data"], validate=True)
        except (TypeError, ValueError) as exc:
            raise PydanticCustomError("array_wire", "bad array: {err}", {"err": str(exc)}) from None
        if dtype.kind not in "biuf" or any(n < 0 for n in shape):
            raise PydanticCustomError("array_wire", "bad array dtype or shape")
        count = int(np.prod(shape, dtype=np.int64))
        if count > MAX_ELEMENTS or count * dtype.itemsize != len(raw):
            raise PydanticCustomError(
                "array_wire",
                "array data holds {got} bytes, shape and dtype need {want}",
                {"got": len(raw), "want": count * dtype.itemsize},
            )
        self._check_shape(shape)
        return np.frombuffer(raw, dtype=dtype).reshape(shape)

    # -- serialisation -------------------------------------------------------------------

    def to_wire(self, arr: np.ndarray) -> dict[str, Any]:
        arr = np.ascontiguousarray(arr, dtype=self.dtype)
        return {
            "dtype": self.dtype.str,
            "shape": list(arr.shape),
            "data": base64.b64encode(arr.data).decode("ascii"),
        }

    # -- pydantic hooks ------------------------------------------------------------------

    def __get_pydantic_core_schema__(
        self, _source: Any, _handler: GetCoreSchemaHandler
    ) -> core_schema.CoreSchema:
        return core_schema.no_info_plain_validator_function(
            self.validate,
            serialization=core_schema.plain_serializer_function_ser_schema(
                self.to_wire, when_used="json"
            ),
        )

    def __get_pydantic_json_schema__(
        self, _schema: core_schema.CoreSchema, _handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        return {
            "type": "object",
            "description": (
                f"array of {self.dtype.name}, shape "
                f"{[('N' if n is None else n) for n in self.shape]}: raw little-endian bytes, "
                "base64-encoded"
            ),
            "properties": {
                "dtype": {"type": "string", "const": self.dtype.str},
                "shape": {"type": "array", "items": {"type": "integer", "minimum": 0}},
                "data": {"type": "string", "contentEncoding": "base64"},
            },
            "required": ["dtype", "shape", "data"],
            "additionalProperties": False,
        }


def Array(dtype: str, *shape: int | None, finite: bool = True) -> Any:
    """An ndarray field, e.g. `Array("<f4", None, 3)` for N points of three coordinates."""
    return Annotated[np.ndarray, ArraySpec(dtype, shape, finite)]


def arrays_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b))
