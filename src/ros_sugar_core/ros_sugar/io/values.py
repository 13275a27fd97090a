"""One rule for what a scalar field can hold, for condition references and message fields alike.

Booleans are bools; integers are ints (or integral floats) within the range of the field's
IDL type; floats are finite numbers, within float32's range on a float32 field; strings are
strs within the field's bound that a message can carry (`text_error`: UTF-8 encodable, no NUL);
a byte is ``bytes`` of length 1 or an int 0..255.
"""

from __future__ import annotations

import math
import numbers
import struct
from typing import Any

from .._shown import shown
from ..errors import InvalidFieldValue
from .fields import FieldType, Kind


def scalar_value(field: FieldType, value: Any) -> Any:
    """`value` as the builtin that `field` (a scalar field) stores; InvalidFieldValue otherwise."""
    kind = field.kind
    if kind is Kind.BOOL:
        if isinstance(value, bool):
            return value
        raise InvalidFieldValue(value, "a bool")
    if kind in (Kind.INT, Kind.FLOAT):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise InvalidFieldValue(value, "a number")
        return _integer(field, value) if kind is Kind.INT else _real(field, value)
    if kind is Kind.STRING:
        if not isinstance(value, str):
            raise InvalidFieldValue(value, "a str")
        problem = text_error(value)
        if problem is not None:
            raise InvalidFieldValue(value, f"a str a message can carry ({problem})")
        if field.max_size is not None and len(value) > field.max_size:
            raise InvalidFieldValue(value, f"a str of at most {field.max_size} characters ({field.ros_name})")
        return value
    if kind is Kind.BYTE:
        if isinstance(value, bytes) and len(value) == 1:
            return value
        if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 255:
            return bytes([value])
        raise InvalidFieldValue(value, "a single byte (bytes of length 1, or an int 0..255)")
    raise InvalidFieldValue(value, f"a single value: {field.ros_name} is not a scalar field")


def text_error(text: str) -> str | None:
    """Why a ROS string cannot carry `text` as it is, or None.

    A lone surrogate (``"\\ud800"``, a valid JSON escape) has no UTF-8 encoding: publishing it
    raises every time. rosidl strings are C strings: a NUL would cut the text short on the wire.
    """
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        return f"{shown(text[exc.start])} at [{exc.start}] is a lone surrogate: not UTF-8 text"
    if "\0" in text:
        return f"NUL at [{text.index(chr(0))}]: a ROS string ends at the first NUL"
    return None


def _integer(field: FieldType, value: Any) -> int:
    if not isinstance(value, numbers.Integral):
        number = float(value)
        if not number.is_integer():
            raise InvalidFieldValue(value, f"an integer ({field.ros_name} is an integer field)")
        value = int(number)
    number = int(value)
    low, high = field.int_range or (-math.inf, math.inf)
    if not low <= number <= high:
        raise InvalidFieldValue(value, f"within the range of {field.ros_name} [{low}, {high}]")
    return number


def _real(field: FieldType, value: Any) -> float:
    try:
        number = float(value)
    except OverflowError as exc:
        raise InvalidFieldValue(value, "within the range of a float64") from exc
    if math.isnan(number):
        raise InvalidFieldValue(value, "a number (NaN never compares equal, nor less, nor greater)")
    if math.isinf(number):
        raise InvalidFieldValue(value, "a finite number")
    if field.float32 and math.isinf(to_float32(number)):
        raise InvalidFieldValue(value, "within the range of a float32 (about ±3.4028235e38)")
    return number


def to_float32(number: float) -> float:
    """`number` rounded to single precision (inf beyond float32's range: native packing never raises)."""
    return float(struct.unpack("f", struct.pack("f", number))[0])
