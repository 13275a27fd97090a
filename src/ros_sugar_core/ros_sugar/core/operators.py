"""The fixed table of condition operators: the only operators a condition, or its JSON, can name.

Each operator says which field kinds it applies to, what reference it takes, how it evaluates
(`func`, the reference implementation) and, where Python has one, the inline expression the
condition compiler emits (`expr`, with ``{v}`` the field value and ``{r}`` the reference).
"""

from __future__ import annotations

import enum
import operator
from collections.abc import Callable, Sequence
from typing import Any

import attrs

from ..io.fields import Kind


class ConditionLogicOp(enum.Enum):
    """How a composite condition combines its parts (Kleene three-valued logic)."""

    AND = "and"
    OR = "or"
    NOT = "not"


class RefShape(enum.Enum):
    """What reference an operator takes."""

    NONE = "none"  # is_true, is_false, any
    VALUE = "value"  # one value of the field's type (a whole sequence for == on a sequence)
    CHOICES = "choices"  # a collection of values of the field's type (is_in, not_in)
    ELEMENT = "element"  # one element of the sequence (or a substring of the string)
    ELEMENTS = "elements"  # a collection of elements (or substrings)


def _seq_equal(value: Sequence[Any], ref: Sequence[Any]) -> bool:
    return len(value) == len(ref) and all(a == b for a, b in zip(value, ref))


def _contains_all(value: Sequence[Any], ref: frozenset[Any]) -> bool:
    # few references: C-level scans; more: one pass over the value (ROS arrays box each element)
    if len(ref) <= 2 or isinstance(value, str):
        return all(r in value for r in ref)
    return ref.issubset(value)


def _contains_any(value: Sequence[Any], ref: frozenset[Any]) -> bool:
    if len(ref) <= 2 or isinstance(value, str):
        return any(r in value for r in ref)
    return not ref.isdisjoint(value)


@attrs.frozen
class Operator:
    name: str
    symbol: str
    kinds: frozenset[Kind]
    ref: RefShape
    func: Callable[[Any, Any], bool]
    expr: str | None = None

    def prepare(self, ref: Any) -> Any:
        """The run-time form of a (validated) reference: a frozenset for collections."""
        return frozenset(ref) if self.ref in (RefShape.CHOICES, RefShape.ELEMENTS) else ref

    def applies_to(self, kind: Kind) -> bool:
        return kind in self.kinds


_ORDERED = frozenset({Kind.INT, Kind.FLOAT, Kind.STRING})
_SCALAR = frozenset({Kind.BOOL, Kind.INT, Kind.FLOAT, Kind.STRING, Kind.BYTE})
_CONTAINERS = frozenset({Kind.SEQUENCE, Kind.STRING})


def _table() -> dict[str, Operator]:
    ops = [
        Operator("eq", "==", _SCALAR | {Kind.SEQUENCE}, RefShape.VALUE, operator.eq, "{v} == {r}"),
        Operator("ne", "!=", _SCALAR | {Kind.SEQUENCE}, RefShape.VALUE, operator.ne, "{v} != {r}"),
        Operator("lt", "<", _ORDERED, RefShape.VALUE, operator.lt, "{v} < {r}"),
        Operator("le", "<=", _ORDERED, RefShape.VALUE, operator.le, "{v} <= {r}"),
        Operator("gt", ">", _ORDERED, RefShape.VALUE, operator.gt, "{v} > {r}"),
        Operator("ge", ">=", _ORDERED, RefShape.VALUE, operator.ge, "{v} >= {r}"),
        Operator("is_in", "is_in", _SCALAR, RefShape.CHOICES, lambda v, r: v in r, "{v} in {r}"),
        Operator("not_in", "not_in", _SCALAR, RefShape.CHOICES, lambda v, r: v not in r, "{v} not in {r}"),
        Operator("contains", "contains", _CONTAINERS, RefShape.ELEMENT, lambda v, r: r in v, "{r} in {v}"),
        Operator("not_contains", "not_contains", _CONTAINERS, RefShape.ELEMENT, lambda v, r: r not in v,
                 "{r} not in {v}"),
        Operator("contains_any", "contains_any", _CONTAINERS, RefShape.ELEMENTS, _contains_any),
        Operator("contains_all", "contains_all", _CONTAINERS, RefShape.ELEMENTS, _contains_all),
        Operator("not_contains_any", "not_contains_any", _CONTAINERS, RefShape.ELEMENTS,
                 lambda v, r: not _contains_any(v, r)),
        Operator("not_contains_all", "not_contains_all", _CONTAINERS, RefShape.ELEMENTS,
                 lambda v, r: not _contains_all(v, r)),
        Operator("is_true", "is_true", frozenset({Kind.BOOL}), RefShape.NONE, lambda v, _r: bool(v), "bool({v})"),
        Operator("is_false", "is_false", frozenset({Kind.BOOL}), RefShape.NONE, lambda v, _r: not v, "not {v}"),
        # OnAny: fresh data present on the topic; reads no field
        Operator("any", "any", frozenset({Kind.MESSAGE}), RefShape.NONE, lambda _v, _r: True, "True"),
    ]
    return {op.name: op for op in ops}


OPERATORS: dict[str, Operator] = _table()
SEQUENCE_EQ: dict[str, Callable[[Any, Any], bool]] = {"eq": _seq_equal, "ne": lambda v, r: not _seq_equal(v, r)}
