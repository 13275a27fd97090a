"""The fixed table of condition operators: the only operators a condition, or its JSON, can name.

Each operator says which field kinds it applies to, what reference it takes, how it evaluates
(`func`, the reference implementation), where Python has one, the inline expression the
condition compiler emits (`expr`, with ``{v}`` the field value and ``{r}`` the reference), and
its `Semantics`, what ``sugar check`` reasons with (an operator without them is reported there).
"""

from __future__ import annotations

import array
import enum
import operator
from collections.abc import Callable, Sequence
from typing import Any

import attrs

from ..io.fields import FieldType, Kind


class ConditionLogicOp(enum.Enum):
    """How a composite condition combines its parts (Kleene three-valued logic); NONE: a leaf's.

    NONE is what `Condition.logic_operator` says of a leaf; no composite and no JSON has it.
    """

    AND = "and"
    OR = "or"
    NOT = "not"
    NONE = "none"


class RefShape(enum.Enum):
    """What reference an operator takes."""

    NONE = "none"  # is_true, is_false, any
    VALUE = "value"  # one value of the field's type (a whole sequence for == on a sequence)
    CHOICES = "choices"  # a collection of values of the field's type (is_in, not_in)
    ELEMENT = "element"  # one element of the sequence (or a substring of the string)
    ELEMENTS = "elements"  # a collection of elements (or substrings)


class Semantics(enum.Enum):
    """How a leaf's truth depends on its field's value: the interval semantics ``sugar check`` reasons with.

    ORDER and EQUALITY leaves are decided by the value alone, through `Operator.func`: the checker cuts
    the field's domain at the references into intervals (or the points and "any other value") and
    tries one value of each. An OPAQUE leaf is a free boolean per reference (`Operator.negates` names
    the operator it is the negation of); a PRESENCE leaf is TRUE whenever its topic has fresh data.
    """

    ORDER = "order"  # TRUE on an interval of an ordered domain bounded by the reference: <, <=, >, >=
    EQUALITY = "equality"  # TRUE on the reference value(s) or off them: ==, !=, is_in, not_in, is_true, is_false
    OPAQUE = "opaque"  # not decided by the value as a point of a domain: contains* on sequences and strings
    PRESENCE = "presence"  # reads no field: TRUE on fresh data (any)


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
    semantics: Semantics | None = None  # None: `sugar check` cannot reason about it, and says so
    negates: str | None = None  # the operator this one is the negation of (an OPAQUE one's `not_` form)

    def prepare(self, ref: Any) -> Any:
        """The run-time form of a (validated) reference: a frozenset for collections."""
        return frozenset(ref) if self.ref in (RefShape.CHOICES, RefShape.ELEMENTS) else ref

    def applies_to(self, kind: Kind) -> bool:
        return kind in self.kinds


_ORDERED = frozenset({Kind.INT, Kind.FLOAT, Kind.STRING})
_SCALAR = frozenset({Kind.BOOL, Kind.INT, Kind.FLOAT, Kind.STRING, Kind.BYTE})
_CONTAINERS = frozenset({Kind.SEQUENCE, Kind.STRING})


def _table() -> dict[str, Operator]:
    order, equality, opaque = Semantics.ORDER, Semantics.EQUALITY, Semantics.OPAQUE
    ops = [
        Operator("eq", "==", _SCALAR | {Kind.SEQUENCE}, RefShape.VALUE, operator.eq, "{v} == {r}", equality),
        Operator("ne", "!=", _SCALAR | {Kind.SEQUENCE}, RefShape.VALUE, operator.ne, "{v} != {r}", equality),
        Operator("lt", "<", _ORDERED, RefShape.VALUE, operator.lt, "{v} < {r}", order),
        Operator("le", "<=", _ORDERED, RefShape.VALUE, operator.le, "{v} <= {r}", order),
        Operator("gt", ">", _ORDERED, RefShape.VALUE, operator.gt, "{v} > {r}", order),
        Operator("ge", ">=", _ORDERED, RefShape.VALUE, operator.ge, "{v} >= {r}", order),
        Operator("is_in", "is_in", _SCALAR, RefShape.CHOICES, lambda v, r: v in r, "{v} in {r}", equality),
        Operator("not_in", "not_in", _SCALAR, RefShape.CHOICES, lambda v, r: v not in r, "{v} not in {r}", equality),
        Operator("contains", "contains", _CONTAINERS, RefShape.ELEMENT, lambda v, r: r in v, "{r} in {v}", opaque),
        Operator("not_contains", "not_contains", _CONTAINERS, RefShape.ELEMENT, lambda v, r: r not in v,
                 "{r} not in {v}", opaque, negates="contains"),
        Operator("contains_any", "contains_any", _CONTAINERS, RefShape.ELEMENTS, _contains_any, semantics=opaque),
        Operator("contains_all", "contains_all", _CONTAINERS, RefShape.ELEMENTS, _contains_all, semantics=opaque),
        Operator("not_contains_any", "not_contains_any", _CONTAINERS, RefShape.ELEMENTS,
                 lambda v, r: not _contains_any(v, r), semantics=opaque, negates="contains_any"),
        Operator("not_contains_all", "not_contains_all", _CONTAINERS, RefShape.ELEMENTS,
                 lambda v, r: not _contains_all(v, r), semantics=opaque, negates="contains_all"),
        Operator("is_true", "is_true", frozenset({Kind.BOOL}), RefShape.NONE, lambda v, _r: bool(v), "bool({v})",
                 equality),
        Operator("is_false", "is_false", frozenset({Kind.BOOL}), RefShape.NONE, lambda v, _r: not v, "not {v}",
                 equality),
        # OnAny: fresh data present on the topic; reads no field
        Operator("any", "any", frozenset({Kind.MESSAGE}), RefShape.NONE, lambda _v, _r: True, "True",
                 Semantics.PRESENCE),
    ]
    return {op.name: op for op in ops}


OPERATORS: dict[str, Operator] = _table()


# --- specialisations for sequence fields -------------------------------------------------------
def _as_numpy(value: Any) -> Any:
    """A zero-copy numpy view of a ROS numeric sequence (array.array or numpy array)."""
    import numpy  # here, not at import: 0.18 s of every component process's start-up, for conditions few use

    if isinstance(value, array.array):
        return numpy.frombuffer(value, dtype=value.typecode)
    return numpy.asarray(value)


def _has_all(value: Any, ref: tuple[Any, ...]) -> bool:
    view = _as_numpy(value)
    return all(bool((view == r).any()) for r in ref)


def _has_any(value: Any, ref: tuple[Any, ...]) -> bool:
    view = _as_numpy(value)
    return any(bool((view == r).any()) for r in ref)


_SEQUENCE_EQ: dict[str, Callable[[Any, Any], bool]] = {
    "eq": _seq_equal,
    "ne": lambda v, r: not _seq_equal(v, r),
}
# numeric sequences are scanned in numpy over a view: no boxing of each element
_NUMERIC_CONTAINS: dict[str, Callable[[Any, Any], bool]] = {
    "contains": _has_all,
    "not_contains": lambda v, r: not _has_all(v, r),
    "contains_all": _has_all,
    "contains_any": _has_any,
    "not_contains_all": lambda v, r: not _has_all(v, r),
    "not_contains_any": lambda v, r: not _has_any(v, r),
}


def implementation(op: Operator, field: FieldType, ref: Any) -> tuple[Callable[[Any, Any], bool] | None, Any]:
    """How `op` evaluates on `field`: (function, run-time reference).

    The function is None where the operator's inline `expr` applies as it is.
    """
    if field.kind is Kind.SEQUENCE:
        assert field.element is not None
        if op.name in _SEQUENCE_EQ:
            return _SEQUENCE_EQ[op.name], ref
        if op.name in _NUMERIC_CONTAINS and field.element.kind in (Kind.INT, Kind.FLOAT):
            return _NUMERIC_CONTAINS[op.name], (ref,) if op.ref is RefShape.ELEMENT else ref
    return (None if op.expr is not None else op.func), op.prepare(ref)
