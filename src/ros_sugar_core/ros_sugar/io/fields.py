"""What a message field is, read from the generated class's ``SLOT_TYPES`` (no instance needed)."""

from __future__ import annotations

import enum
import importlib
import keyword
from collections.abc import Callable
from typing import Any

import attrs
from rosidl_parser import definition as idl

from .._shown import shown
from ..errors import InvalidIndex, InvalidPathStep, UnknownField
from ..limits import INT64_MAX, INT64_MIN
from .msg_types import type_name

PathStep = str | int


class Kind(enum.Enum):
    """How a field's value behaves in Python."""

    BOOL = "bool"
    INT = "int"
    FLOAT = "float"
    STRING = "string"
    BYTE = "byte"
    MESSAGE = "message"
    SEQUENCE = "sequence"


@attrs.frozen
class FieldType:
    """The type of one field (or of the message itself, for an empty path)."""

    kind: Kind
    ros_name: str
    msg_class: type | None = None
    element: FieldType | None = None
    size: int | None = None  # fixed array length
    max_size: int | None = None  # upper bound of a bounded sequence or string (char: 1)
    float32: bool = False  # a float stored at single precision
    numpy: bool = False  # values come out of a numpy array (numpy scalars, numpy.bool_ comparisons)
    int_range: tuple[int, int] | None = None  # (min, max) of an integer field, from its IDL type


def _bits(signed: bool, bits: int) -> tuple[int, int]:
    return (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)


_INT_RANGES = {
    "int8": _bits(True, 8), "uint8": _bits(False, 8),
    "int16": _bits(True, 16), "short": _bits(True, 16),
    "uint16": _bits(False, 16), "unsigned short": _bits(False, 16),
    "int32": _bits(True, 32), "long": _bits(True, 32),
    "uint32": _bits(False, 32), "unsigned long": _bits(False, 32),
    "int64": _bits(True, 64), "long long": _bits(True, 64),
    "uint64": _bits(False, 64), "unsigned long long": _bits(False, 64),
}


def message_field_type(msg_class: type) -> FieldType:
    return FieldType(Kind.MESSAGE, type_name(msg_class), msg_class=msg_class)


def _nested_class(t: Any) -> type:
    module = importlib.import_module(".".join(t.namespaces))
    cls: type = getattr(module, t.name)
    return cls


def _from_idl(t: Any, ros_name: str, *, in_numpy: bool = False) -> FieldType:
    if isinstance(t, idl.BasicType):
        name = t.typename
        if name == "boolean":
            return FieldType(Kind.BOOL, ros_name, numpy=in_numpy)
        if name in idl.FLOATING_POINT_TYPES:
            return FieldType(Kind.FLOAT, ros_name, float32=name == "float", numpy=in_numpy)
        if name in idl.INTEGER_TYPES:
            return FieldType(Kind.INT, ros_name, numpy=in_numpy, int_range=_INT_RANGES[name])
        if name in idl.CHARACTER_TYPES:
            return FieldType(Kind.STRING, ros_name, max_size=1)
        return FieldType(Kind.BYTE, ros_name)  # octet
    if isinstance(t, idl.AbstractGenericString):
        bound = t.maximum_size if t.has_maximum_size() else None
        return FieldType(Kind.STRING, ros_name, max_size=bound)
    if isinstance(t, idl.NamespacedType):
        return message_field_type(_nested_class(t))
    if isinstance(t, idl.AbstractNestedType):
        vt = t.value_type
        numeric = isinstance(vt, idl.BasicType) and (
            vt.typename in idl.FLOATING_POINT_TYPES or vt.typename in idl.INTEGER_TYPES
        )
        is_array = isinstance(t, idl.Array)
        element = _from_idl(vt, _element_name(ros_name), in_numpy=is_array and numeric)
        bound = t.maximum_size if isinstance(t, idl.BoundedSequence) else None
        return FieldType(Kind.SEQUENCE, ros_name, element=element, size=t.size if is_array else None,
                         max_size=bound)
    raise InvalidPathStep(f"unsupported field type {ros_name!r}")


def _element_name(ros_name: str) -> str:
    if ros_name.startswith("sequence<"):
        return ros_name[len("sequence<"):].split(",")[0].rstrip(">")
    return ros_name.split("[")[0]


def field_names(msg_class: type) -> list[str]:
    return list(msg_class.get_fields_and_field_types())  # type: ignore[attr-defined]


def child(parent: FieldType, step: PathStep, where: str) -> FieldType:
    """The type reached by one path step from `parent`; `where` names the path so far in errors."""
    if isinstance(step, bool) or not isinstance(step, (str, int)):
        raise InvalidPathStep(f"{where}: a path step must be a field name or an int index, got {shown(step)}")
    if isinstance(step, int):
        if parent.kind is not Kind.SEQUENCE or parent.element is None:
            raise InvalidPathStep(f"{where}: cannot index [{shown(step)}] into {parent.ros_name}: it is not a sequence")
        if not INT64_MIN <= step <= INT64_MAX:
            raise InvalidIndex(f"{where}: index [{shown(step)}] is beyond int64: no sequence is that long")
        limit = parent.size if parent.size is not None else parent.max_size
        if limit is not None and not -limit <= step < limit:
            raise InvalidIndex(f"{where}: index [{step}] out of range for {parent.ros_name}")
        return parent.element
    if parent.kind is not Kind.MESSAGE or parent.msg_class is None:
        raise UnknownField(f"{where}: {parent.ros_name} has no field {step!r}: it is not a message")
    fields = parent.msg_class.get_fields_and_field_types()  # type: ignore[attr-defined]
    if step not in fields or not step.isidentifier() or keyword.iskeyword(step):
        raise UnknownField(
            f"{where}: {parent.ros_name} has no field {step!r}; its fields are: {', '.join(fields) or '(none)'}"
        )
    index = list(fields).index(step)
    return _from_idl(parent.msg_class.SLOT_TYPES[index], fields[step])  # type: ignore[attr-defined]


def field_label(topic_name: str, path: tuple[PathStep, ...]) -> str:
    """``/odom.pose.pose.position.x``, or the topic name alone for the whole message."""
    return f"{topic_name}.{render_path(path)}" if path else topic_name


def render_path(path: tuple[PathStep, ...]) -> str:
    """``pose.pose.position.x`` / ``ranges[0]``."""
    out = ""
    for step in path:
        out += f"[{shown(step)}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


class _Missing:
    """A path step that could not be read (index out of range at run time)."""

    def __repr__(self) -> str:
        return "MISSING"


MISSING: Any = _Missing()


def read_path(msg: Any, path: tuple[PathStep, ...]) -> Any:
    """The value at `path` in `msg` (raises IndexError on an index out of range)."""
    value = msg
    for step in path:
        value = value[step] if isinstance(step, int) else getattr(value, step)
    return value


def safe_reader(path: tuple[PathStep, ...]) -> Callable[[Any], Any]:
    """A function msg -> value at `path`, or `MISSING` where an index is out of range."""

    def read(msg: Any) -> Any:
        try:
            return read_path(msg, path)
        except IndexError:
            return MISSING

    return read
