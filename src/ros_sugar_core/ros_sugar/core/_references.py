"""Check and normalise a condition's reference value against the field it is compared with."""

from __future__ import annotations

import numbers
import struct
from typing import Any

from ..errors import InvalidCondition, InvalidReference
from ..io.fields import FieldType, Kind, field_names
from .operators import Operator, RefShape

_COLLECTIONS = (list, tuple, set, frozenset)


def _float32(x: float) -> float:
    try:
        return float(struct.unpack("f", struct.pack("f", x))[0])
    except OverflowError:  # beyond float32's range: compares the same unrounded
        return x


def _wrong(where: str, field: FieldType, value: Any, expected: str) -> InvalidReference:
    return InvalidReference(
        f"{where}: field is {field.ros_name}; reference {value!r} ({type(value).__name__}) is not {expected}"
    )


def normalize_value(field: FieldType, value: Any, where: str) -> Any:
    """`value` as a builtin of the field's type: float32 fields round it to single precision."""
    kind = field.kind
    if kind is Kind.BOOL:
        if isinstance(value, bool):
            return value
        raise _wrong(where, field, value, "a bool")
    if kind in (Kind.INT, Kind.FLOAT):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise _wrong(where, field, value, "a number")
        if kind is Kind.INT and isinstance(value, numbers.Integral):
            return int(value)
        return _float32(float(value)) if field.float32 else float(value)
    if kind is Kind.STRING:
        if isinstance(value, str):
            return value
        raise _wrong(where, field, value, "a str")
    if kind is Kind.BYTE:
        if isinstance(value, bytes) and len(value) == 1:
            return value
        raise _wrong(where, field, value, "a single byte (bytes of length 1)")
    if kind is Kind.SEQUENCE:
        assert field.element is not None
        if not isinstance(value, _COLLECTIONS) or isinstance(value, (set, frozenset)):
            raise _wrong(where, field, value, f"a list of {field.element.ros_name}")
        if field.size is not None and len(value) != field.size:
            raise _wrong(where, field, value, f"a list of {field.size} values")
        return tuple(normalize_value(field.element, v, f"{where}[{i}]") for i, v in enumerate(value))
    raise InvalidCondition(f"{where}: cannot compare a whole message ({field.ros_name}); compare one of its fields")


def _collection(field: FieldType, value: Any, where: str, item: Any) -> tuple[Any, ...]:
    if not isinstance(value, _COLLECTIONS):
        raise _wrong(where, field, value, "a list of values")
    if not value:
        raise InvalidCondition(f"{where}: the list of reference values is empty")
    items = sorted(value, key=repr) if isinstance(value, (set, frozenset)) else value
    return tuple(item(v) for v in items)


def normalize_ref(op: Operator, field: FieldType, ref: Any, where: str) -> Any:
    """Validate `ref` for `op` on `field`; returns the JSON-friendly normal form (tuples for lists)."""
    if field.kind is Kind.MESSAGE and op.name != "any":
        fields = ", ".join(field_names(field.msg_class)) if field.msg_class else ""
        raise InvalidCondition(f"{where}: cannot compare a whole message ({field.ros_name}); "
                               f"compare one of its fields ({fields})")
    if not op.applies_to(field.kind):
        kinds = ", ".join(sorted(k.value for k in op.kinds))
        raise InvalidCondition(f"{where}: operator '{op.name}' does not apply to {field.ros_name} "
                               f"(it applies to: {kinds})")
    shape = op.ref
    if shape is RefShape.NONE:
        if ref is not None:
            raise InvalidCondition(f"{where}: operator '{op.name}' takes no reference value, got {ref!r}")
        return None
    if shape is RefShape.VALUE:
        return normalize_value(field, ref, where)
    if shape is RefShape.CHOICES:
        return _collection(field, ref, where, lambda v: normalize_value(field, v, where))

    def element(v: Any) -> Any:
        if field.kind is Kind.STRING:
            if not isinstance(v, str):
                raise _wrong(where, field, v, "a str (a substring)")
            return v
        assert field.element is not None
        return normalize_value(field.element, v, where)

    if shape is RefShape.ELEMENT:
        return element(ref)
    return _collection(field, ref, where, element)
