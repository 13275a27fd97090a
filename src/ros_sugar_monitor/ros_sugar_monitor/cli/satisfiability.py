"""Can a condition ever be TRUE, is it TRUE on every message, can two be TRUE at once? Pure logic.

A condition's leaves read *variables*: one field of one topic (``/odom.pose.pose.position.x``).
Leaves over the same variable constrain the same value, so ``x < 5 & x > 10`` can never hold.
Each variable's domain is cut into regions by the reference values its leaves compare with:
for an ordered field (ints, floats, strings) the constants themselves and the open intervals
between and around them; for equality-only fields (bools, bytes, sequences compared with
``==``) the constants and "any other value". One representative value per region decides every
leaf the same way as any other value of that region, so evaluating the condition on every
combination of representatives is exact: a TRUE combination is a witness, none means never TRUE.

- Integers have their IDL range (``uint8``: 0..255) and no value strictly between n and n+1;
  the representatives of an open interval are its bounds' neighbours (c+1, c-1). A ROS string
  holds no NUL, so the least string above s is s + chr(1). Floats use the
  neighbouring double, or float32 for ``float32`` fields; NaN is left aside (on NaN every order
  comparison is false: a condition "true on every message" is so for every number).
- Leaves whose value a variable does not determine alone (``contains*`` on sequences and strings)
  are opaque: each distinct leaf is a free boolean, its ``not_*`` form its negation.
- OnAny leaves (``Event(topic)``) are TRUE whenever their topic has fresh data.

Which of these a leaf is, its operator says (`ros_sugar.core.operators.Semantics`), not its name.
A leaf whose operator has no semantics is taken as a free boolean too, which keeps NEVER and ALWAYS
sound (they hold for every value of a free boolean, so for the real leaf); `unreasoned_operators`
names those operators, and ``sugar check`` reports them.

Everything is evaluated with fresh data on every topic: in Kleene logic a condition that is TRUE
with some data unknown is TRUE for every value of that data, so "never TRUE on fresh data" is
never TRUE at all. The search stops at `MAX_COMBINATIONS` (then the answer is None: undecided).
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import attrs
import numpy

from ros_sugar.core.condition import Condition
from ros_sugar.core.operators import ConditionLogicOp, RefShape, Semantics
from ros_sugar.io.fields import FieldType, Kind, PathStep, field_label

__all__ = ["MAX_COMBINATIONS", "Verdict", "always_true", "can_be_true", "jointly_possible", "unreasoned_operators",
           "variables_of"]

MAX_COMBINATIONS = 200_000
_VALUE = frozenset({Semantics.ORDER, Semantics.EQUALITY})


class Verdict(enum.Enum):
    NEVER = "never"  # no data makes it TRUE
    ALWAYS = "always"  # TRUE whatever the (fresh) data
    SOMETIMES = "sometimes"
    UNDECIDED = "undecided"  # too many combinations to try


@attrs.frozen
class Variable:
    """One field of one topic: what leaves over the same field constrain together."""

    topic: str
    path: tuple[PathStep, ...]

    def __str__(self) -> str:
        return field_label(self.topic, self.path)


def _variable(leaf: Condition) -> Variable:
    assert leaf.topic is not None
    return Variable(leaf.topic.name, leaf.path)


def _is_value_leaf(leaf: Condition) -> bool:
    """A leaf decided by its variable's value alone (an order or equality test on a value)."""
    return leaf.op.semantics in _VALUE


def _is_presence(leaf: Condition) -> bool:
    return leaf.op.semantics is Semantics.PRESENCE


def unreasoned_operators(condition: Condition) -> list[str]:
    """The operators of `condition`'s leaves that have no `Semantics`: reasoned about as free booleans only."""
    return sorted({leaf.op.name for leaf in condition.leaves() if leaf.op.semantics is None})


def _constants(leaf: Condition) -> tuple[Any, ...]:
    return tuple(leaf.ref) if leaf.op.ref is RefShape.CHOICES else (leaf.ref,)


def _float_neighbours(field: FieldType, c: float) -> tuple[float, float]:
    if field.float32:
        f = numpy.float32(c)
        with numpy.errstate(over="ignore"):
            down, up = numpy.nextafter(f, numpy.float32(-numpy.inf)), numpy.nextafter(f, numpy.float32(numpy.inf))
        return float(down), float(up)
    return math.nextafter(c, -math.inf), math.nextafter(c, math.inf)


def _representatives(field: FieldType, constants: Iterable[Any]) -> list[Any]:
    """One value of each region the constants cut the field's domain into (see the module doc)."""
    consts = set(constants)
    kind = field.kind
    if kind is Kind.BOOL:
        return [False, True]
    if kind is Kind.INT:
        lo, hi = field.int_range or (-(1 << 63), (1 << 63) - 1)
        points: set[Any] = {lo, hi}
        for c in consts:  # a float reference (legal beyond the range, `> -0.5`) cuts between two integers
            low, high = (c, c) if isinstance(c, int) else (math.floor(c), math.ceil(c))
            points.update((low - 1, low, high, high + 1))
        return sorted(p for p in points if lo <= p <= hi)
    if kind is Kind.FLOAT:
        points = {-math.inf, math.inf, 0.0}  # a float field can hold the infinities (NaN: see the module doc)
        for c in consts:
            points.update((c, *_float_neighbours(field, float(c))))
        return sorted(points)
    if kind is Kind.STRING:
        points = {""} | consts | {c + "\x01" for c in consts}  # the least string above s (no NUL in ROS strings)
        return sorted(points)
    if kind is Kind.BYTE:
        values = sorted(consts)
        other = next((bytes([i]) for i in range(256) if bytes([i]) not in consts), None)
        return values + ([other] if other is not None else [])
    # a sequence compared with == / != as a whole: the constants, and one value unlike every one
    return [*sorted(consts, key=repr), _OTHER]


class _Other:
    """A value equal to no reference (a sequence unlike every constant)."""

    def __eq__(self, other: object) -> bool:
        return other is self

    def __hash__(self) -> int:
        return 0

    def __repr__(self) -> str:
        return "<another value>"


_OTHER = _Other()


def _leaf_truth(leaf: Condition, value: Any) -> bool:
    """The operator's own reference implementation on one representative (`_OTHER` equals no reference)."""
    return bool(leaf.op.func(value, leaf.op.prepare(leaf.ref)))


Assignment = Mapping[Any, Any]  # Variable -> value, opaque key -> bool


def _opaque_key(leaf: Condition) -> tuple[tuple[Any, ...], bool]:
    """(key, polarity): ``not_contains(x)`` is the negation of ``contains(x)`` (its operator `negates` it)."""
    base = leaf.op.negates or leaf.op.name
    return (str(_variable(leaf)), base, repr(leaf.ref)), leaf.op.negates is None


def _evaluate(condition: Condition, assignment: Assignment) -> bool:
    if condition.is_leaf:
        if _is_presence(condition):
            return True
        if _is_value_leaf(condition):
            return _leaf_truth(condition, assignment[_variable(condition)])
        key, positive = _opaque_key(condition)
        return assignment[key] is positive
    values = (_evaluate(c, assignment) for c in condition.conditions)
    if condition.logic is ConditionLogicOp.NOT:
        return not next(values)
    return all(values) if condition.logic is ConditionLogicOp.AND else any(values)


def variables_of(conditions: Iterable[Condition]) -> dict[Any, list[Any]]:
    """Each variable (or opaque leaf key) the conditions read, with its representative values."""
    constants: dict[Variable, list[Any]] = {}
    fields: dict[Variable, FieldType] = {}
    opaque: dict[Any, list[Any]] = {}
    for condition in conditions:
        for leaf in condition.leaves():
            if _is_presence(leaf):
                continue
            if _is_value_leaf(leaf):
                var = _variable(leaf)
                fields[var] = leaf.field
                consts = constants.setdefault(var, [])
                if leaf.op.ref is not RefShape.NONE:
                    consts.extend(_constants(leaf))
            else:
                opaque[_opaque_key(leaf)[0]] = [False, True]
    domains: dict[Any, list[Any]] = {var: _representatives(fields[var], consts) for var, consts in constants.items()}
    domains.update(opaque)
    return domains


def _search(conditions: list[Condition], want: Callable[[Assignment], bool]) -> Assignment | bool | None:
    """The first assignment for which `want` holds, False if there is none, None if too many to try."""
    domains = variables_of(conditions)
    keys = list(domains)
    total = math.prod(len(domains[k]) for k in keys)
    if total > MAX_COMBINATIONS:
        return None
    for values in itertools.product(*(domains[k] for k in keys)):
        assignment = dict(zip(keys, values))
        if want(assignment):
            return assignment
    return False


def can_be_true(condition: Condition) -> tuple[Verdict, Assignment | None]:
    """(NEVER, None), (SOMETIMES, a witness assignment) or (UNDECIDED, None)."""
    found = _search([condition], lambda a: _evaluate(condition, a))
    if found is None:
        return Verdict.UNDECIDED, None
    if found is False:
        return Verdict.NEVER, None
    assert not isinstance(found, bool)
    return Verdict.SOMETIMES, found


def always_true(condition: Condition) -> Verdict:
    """ALWAYS when TRUE on every combination of fresh data (NaN aside), else SOMETIMES/NEVER/UNDECIDED."""
    counter = _search([condition], lambda a: not _evaluate(condition, a))
    if counter is None:
        return Verdict.UNDECIDED
    if counter is False:
        return Verdict.ALWAYS
    verdict, _ = can_be_true(condition)
    return verdict


def jointly_possible(a: Condition, b: Condition) -> Verdict:
    """SOMETIMES when some fresh data makes both TRUE at once, NEVER when none does, else UNDECIDED."""
    found = _search([a, b], lambda x: _evaluate(a, x) and _evaluate(b, x))
    if found is None:
        return Verdict.UNDECIDED
    return Verdict.NEVER if found is False else Verdict.SOMETIMES
