"""Check and normalise a condition's reference value against the field it is compared with.

A reference that can never match its field is refused, naming the field (a number outside an integer
field's range is legal where the comparison is true of every value, as in ``uint8 > -1``): the rule of
`ros_sugar.io.values` (types, integer ranges, finite floats, float32's range, string bounds),
sizes of fixed and bounded sequences, and non-empty choice lists.
"""

from __future__ import annotations

import math
from typing import Any

from .._shown import shown
from ..errors import InvalidCondition, InvalidFieldValue, InvalidReference
from ..io.fields import FieldType, Kind, field_names
from ..io.values import scalar_value, text_error, to_float32
from .operators import Operator, RefShape

_COLLECTIONS = (list, tuple, set, frozenset)


def _wrong(where: str, field: FieldType, value: Any, expected: str) -> InvalidReference:
    return InvalidReference(
        f"{where}: field is {field.ros_name}; reference {shown(value)} ({type(value).__name__}) is not {expected}"
    )


def normalize_value(field: FieldType, value: Any, where: str) -> Any:
    """`value` as a builtin of the field's type: float32 fields round it to single precision."""
    if field.kind is Kind.MESSAGE:
        raise InvalidCondition(f"{where}: cannot compare a whole message ({field.ros_name}); compare one of its fields")
    if field.kind is Kind.SEQUENCE:
        assert field.element is not None
        if not isinstance(value, (list, tuple)):
            raise _wrong(where, field, value, f"a list of {field.element.ros_name}")
        if field.size is not None and len(value) != field.size:
            raise _wrong(where, field, value, f"a list of {field.size} values")
        if field.max_size is not None and len(value) > field.max_size:
            raise _wrong(where, field, value, f"a list of at most {field.max_size} values")
        return tuple(normalize_value(field.element, v, f"{where}[{i}]") for i, v in enumerate(value))
    try:
        normal = scalar_value(field, value)
    except InvalidFieldValue as exc:
        raise _wrong(where, field, value, exc.expected) from exc
    return to_float32(normal) if field.float32 else normal


def _beyond_range(op: Operator, field: FieldType, ref: Any, where: str) -> int | float | None:
    """A comparison of an integer field with a number: refused when it can never be true (``uint8 < 0``,
    ``== 300``); a number outside the field's range is legal when the comparison is true of every value the
    field can hold (``uint8 > -1``: `sugar check` reports it as true on every message). None: the usual rules
    apply (`ref` within the range, or not a number)."""
    if field.kind is not Kind.INT or field.int_range is None or isinstance(ref, bool) \
            or not isinstance(ref, (int, float)) or (isinstance(ref, float) and not math.isfinite(ref)):
        return None
    low, high = field.int_range
    if low <= ref <= high and not float(ref).is_integer():
        return None  # within the range but no integer: refused as such
    # the ordering and (in)equality operators change their answer only around `ref`: these values decide
    near = (math.floor(ref) - 1, math.floor(ref), math.ceil(ref), math.ceil(ref) + 1)
    if not any(op.func(v, ref) for v in {low, high, *(min(max(v, low), high) for v in near)}):
        raise InvalidReference(f"{where}: '{op.symbol} {shown(ref)}' can never be true: the field is "
                               f"{field.ros_name}, within [{low}, {high}]")
    return None if low <= ref <= high else ref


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
            raise InvalidCondition(f"{where}: operator '{op.name}' takes no reference value, got {shown(ref)}")
        return None
    if shape is RefShape.VALUE:
        beyond = _beyond_range(op, field, ref, where)
        return normalize_value(field, ref, where) if beyond is None else beyond
    if shape is RefShape.CHOICES:
        return _collection(field, ref, where, lambda v: normalize_value(field, v, where))

    def element(v: Any) -> Any:
        if field.kind is Kind.STRING:
            if not isinstance(v, str):
                raise _wrong(where, field, v, "a str (a substring)")
            problem = text_error(v)
            if problem is not None:
                raise _wrong(where, field, v, f"a substring a message can carry ({problem})")
            return v
        assert field.element is not None
        return normalize_value(field.element, v, where)

    if shape is RefShape.ELEMENT:
        return element(ref)
    return _collection(field, ref, where, element)
