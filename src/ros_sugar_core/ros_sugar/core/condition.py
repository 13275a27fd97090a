"""`Condition`: a three-valued predicate over the latest messages of one or more topics.

A leaf reads one field of one topic's latest message and applies an operator of the fixed
table (`ros_sugar.core.operators`). Leaves compose with ``&`` ``|`` ``~`` into AND/OR/NOT
nodes. Evaluation is Kleene logic: a leaf whose topic has no message, or only one older than
the topic's ``data_timeout``, is UNKNOWN (None); ``~UNKNOWN`` is UNKNOWN; ``evaluate`` is True
only for TRUE. Evaluation needs no node and no rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any

import attrs

from .. import _json as J
from .._shown import shown
from ..errors import InvalidCondition, InvalidType
from ..io.fields import MISSING, FieldType, PathStep, child, field_label, safe_reader
from ..io.topic import Topic
from ..limits import MAX_DEPTH
from . import _condition_json
from ._compiler import compile_condition
from ._condition_json import ref_as_json
from ._references import normalize_ref
from .operators import OPERATORS, ConditionLogicOp, Operator, RefShape, implementation
from .topic_cache import TopicCache

Evaluator = Callable[[Mapping[str, Any], Mapping[str, float] | None, float], bool | None]


def resolve_path(topic: Topic, path: tuple[PathStep, ...]) -> FieldType:
    """The field type at `path` of `topic`'s message, validating every step."""
    field = topic.field_type
    for i, step in enumerate(path):
        field = child(field, step, f"'{field_label(topic.name, path[: i + 1])}' ({topic.type_name})")
    return field


@attrs.frozen(repr=False)
class Condition:
    """A leaf (topic, path, operator, ref) or a composite (logic, conditions). Immutable.

    Build leaves with ``topic.msg.field < value`` and composites with ``& | ~``; the
    classmethods `leaf` and `compose` are what those call, and what JSON loading calls.
    A tree deeper than `ros_sugar.limits.MAX_DEPTH` levels cannot be built (nor loaded).
    Sugarcoat's read-only names are kept: `topic_name`, `attribute_path`, `operator_func`,
    `ref_value`, `logic_operator` and `sub_conditions`.
    """

    topic: Topic | None = None
    path: tuple[PathStep, ...] = ()
    operator: str | None = None
    ref: Any = None
    logic: ConditionLogicOp | None = None
    conditions: tuple[Condition, ...] = ()
    _evaluator: Evaluator | None = attrs.field(init=False, eq=False, default=None)
    _field: FieldType | None = attrs.field(init=False, eq=False, default=None)
    _depth: int = attrs.field(init=False, eq=False, default=1)

    def __attrs_post_init__(self) -> None:
        """Every Condition is checked here, however it is built (``topic.msg.x < 1``, `leaf`, `compose`,
        JSON, or the attrs constructor itself): what cannot be evaluated or written as JSON never exists."""
        if self.logic is None:
            self._check_leaf()
        else:
            self._check_composite()

    def _check_leaf(self) -> None:
        if self.conditions:
            raise InvalidCondition("a leaf (no logic) has no sub-conditions; a composite is AND, OR or NOT")
        if not isinstance(self.topic, Topic):
            raise InvalidCondition(f"a leaf condition reads a Topic, got {shown(self.topic)}; build leaves with "
                                   "topic.msg.field < value")
        if not isinstance(self.path, (tuple, list)):
            raise InvalidCondition(f"a leaf's path is a tuple of field names and indices, got {shown(self.path)}")
        path = tuple(self.path)
        op = OPERATORS.get(self.operator) if isinstance(self.operator, str) else None
        if op is None:
            raise InvalidCondition(f"unknown operator {shown(self.operator)}; operators are: {', '.join(OPERATORS)}")
        where = f"'{field_label(self.topic.name, path)}'"
        field = resolve_path(self.topic, path)
        if op.name == "any" and path:
            raise InvalidCondition(f"{where}: operator 'any' reads the whole message, not a field")
        object.__setattr__(self, "path", path)
        object.__setattr__(self, "ref", normalize_ref(op, field, self.ref, where))
        object.__setattr__(self, "_field", field)

    def _check_composite(self) -> None:
        logic = self.logic
        if logic is ConditionLogicOp.NONE:
            raise InvalidCondition("ConditionLogicOp.NONE marks a leaf; a composite is AND, OR or NOT")
        if not isinstance(logic, ConditionLogicOp):
            raise InvalidCondition(f"a composite condition is AND, OR or NOT, got {shown(logic)}")
        if self.topic is not None or self.path or self.operator is not None or self.ref is not None:
            raise InvalidCondition(f"a composite ({logic.name}) has conditions, not a topic, path, operator or ref")
        if not isinstance(self.conditions, (tuple, list)):
            raise InvalidCondition(f"{logic.name} takes a tuple of conditions, got {shown(self.conditions)}")
        conditions = tuple(self.conditions)
        for c in conditions:
            if not isinstance(c, Condition):
                raise InvalidType(f"cannot combine a Condition with {shown(c)} ({type(c).__name__}) using {logic.name}")
        if logic is ConditionLogicOp.NOT and len(conditions) != 1:
            raise InvalidCondition(f"NOT takes exactly one condition, got {len(conditions)}")
        if logic is not ConditionLogicOp.NOT and len(conditions) < 2:
            raise InvalidCondition(f"{logic.name} takes at least two conditions, got {len(conditions)}")
        depth = 1 + max(c._depth for c in conditions)
        if depth > MAX_DEPTH:
            raise InvalidCondition(f"condition tree deeper than {MAX_DEPTH} levels ({logic.name} at "
                                   f"level {depth}); flatten it, e.g. (a & b) & c is one AND")
        object.__setattr__(self, "conditions", conditions)
        object.__setattr__(self, "_depth", depth)

    # --- construction ---------------------------------------------------------------------
    @classmethod
    def leaf(cls, topic: Topic, path: tuple[PathStep, ...], operator: str, ref: Any = None) -> Condition:
        """``topic.msg.<path> <operator> ref``, checked against the message definition."""
        return cls(topic=topic, path=tuple(path), operator=operator, ref=ref)

    @classmethod
    def compose(cls, logic: ConditionLogicOp, conditions: tuple[Condition, ...]) -> Condition:
        """AND, OR (two or more conditions) or NOT (exactly one)."""
        if not isinstance(logic, ConditionLogicOp) or logic is ConditionLogicOp.NONE:
            raise InvalidCondition(f"a composite condition is AND, OR or NOT, got {shown(logic)}")
        return cls(logic=logic, conditions=tuple(conditions))

    def _combine(self, logic: ConditionLogicOp, other: Any) -> Condition:
        if isinstance(other, Topic):  # a Topic in a condition tree is its OnAny leaf
            other = other.any()
        if not isinstance(other, Condition):
            return NotImplemented  # type: ignore[no-any-return]
        parts: list[Condition] = []
        for c in (self, other):  # (a & b) & c is one AND of three: the tree stays shallow
            parts.extend(c.conditions if c.logic is logic else (c,))
        return Condition.compose(logic, tuple(parts))

    def __and__(self, other: Any) -> Condition:
        return self._combine(ConditionLogicOp.AND, other)

    def __or__(self, other: Any) -> Condition:
        return self._combine(ConditionLogicOp.OR, other)

    def __invert__(self) -> Condition:
        return Condition.compose(ConditionLogicOp.NOT, (self,))

    def __bool__(self) -> bool:
        raise InvalidType(
            f"condition {self} has no truth value of its own: combine conditions with & | ~ (not and/or/not), "
            "write 0 < x < 5 as (x > 0) & (x < 5), and evaluate with condition.evaluate(cache)"
        )

    # --- structure ------------------------------------------------------------------------
    @property
    def is_leaf(self) -> bool:
        return self.logic is None

    @property
    def op(self) -> Operator:
        assert self.operator is not None
        return OPERATORS[self.operator]

    @property
    def field(self) -> FieldType:
        if self._field is None:
            assert self.topic is not None
            object.__setattr__(self, "_field", resolve_path(self.topic, self.path))
        assert self._field is not None
        return self._field

    def leaves(self) -> Iterator[Condition]:
        if self.is_leaf:
            yield self
        else:
            for c in self.conditions:
                yield from c.leaves()

    def topics(self) -> dict[str, Topic]:
        """The topics this condition reads, by name."""
        return {leaf.topic.name: leaf.topic for leaf in self.leaves() if leaf.topic is not None}

    def depth(self) -> int:
        """Levels of the tree: 1 for a leaf."""
        return self._depth

    # --- Sugarcoat's names (read-only views) -------------------------------------------------
    @property
    def topic_name(self) -> str | None:
        """The leaf's topic name (None on a composite)."""
        return self.topic.name if self.topic is not None else None

    @property
    def attribute_path(self) -> list[PathStep]:
        """The leaf's path into the message, e.g. ``["pose", "pose", "position", "x"]``."""
        return list(self.path)

    @property
    def operator_func(self) -> Callable[[Any, Any], bool] | None:
        """The leaf's operator as a callable (``operator.lt`` for ``<``); None on a composite."""
        return self.op.func if self.operator is not None else None

    @property
    def ref_value(self) -> Any:
        """The leaf's reference value in its JSON form (lists for sequences, an int 0..255 for a byte)."""
        return ref_as_json(self.ref)

    @property
    def logic_operator(self) -> ConditionLogicOp:
        """AND, OR or NOT on a composite; NONE on a leaf."""
        return self.logic if self.logic is not None else ConditionLogicOp.NONE

    @property
    def sub_conditions(self) -> list[Condition]:
        """The parts of a composite (empty on a leaf)."""
        return list(self.conditions)

    def __str__(self) -> str:
        if self.is_leaf:
            assert self.topic is not None
            target = field_label(self.topic.name, self.path)
            op = self.op
            if op.ref is RefShape.NONE:
                return f"{target}.{op.symbol}()"
            if op.symbol.isidentifier():
                return f"{target}.{op.symbol}({list(self.ref) if isinstance(self.ref, tuple) else self.ref!r})"
            return f"{target} {op.symbol} {self.ref!r}"
        if self.logic is ConditionLogicOp.NOT:
            return f"~({self.conditions[0]})"
        joiner = " & " if self.logic is ConditionLogicOp.AND else " | "
        return joiner.join(f"({c})" for c in self.conditions)

    def __repr__(self) -> str:
        return f"Condition({self})"

    # --- evaluation -----------------------------------------------------------------------
    def truth(self, cache: Mapping[str, Any], now: float | None = None) -> bool | None:
        """TRUE (True), FALSE (False) or UNKNOWN (None) on `cache`.

        A `TopicCache` knows when each message arrived, so stale data is UNKNOWN (`now`
        defaults to the cache's clock); any other mapping counts every entry as fresh.
        """
        evaluator = self._evaluator
        if evaluator is None:
            evaluator = compile_condition(self)
            object.__setattr__(self, "_evaluator", evaluator)
        if type(cache) is TopicCache:
            return evaluator(cache.messages, cache.received, cache.clock() if now is None else now)
        return evaluator(cache, None, 0.0)

    def evaluate(self, cache: Mapping[str, Any], now: float | None = None) -> bool:
        """True only when the condition is TRUE on `cache` (UNKNOWN and FALSE are both False)."""
        return self.truth(cache, now) is True

    def interpret(self, messages: Mapping[str, Any], received: Mapping[str, float] | None, now: float) -> bool | None:
        """The reference evaluator (tree walk), which the compiled one must agree with."""
        if not self.is_leaf:
            values = [c.interpret(messages, received, now) for c in self.conditions]
            if self.logic is ConditionLogicOp.NOT:
                return None if values[0] is None else not values[0]
            dominant = self.logic is ConditionLogicOp.OR  # True dominates OR, False dominates AND
            if dominant in values:
                return dominant
            return None if None in values else not dominant
        assert self.topic is not None
        msg = messages.get(self.topic.name)
        if msg is None or is_stale(self.topic, received, now):
            return None
        op = self.op
        if op.name == "any":
            return True
        value = safe_reader(self.path)(msg)
        if value is MISSING:
            return None
        func, ref = implementation(op, self.field, self.ref)
        return bool((func or op.func)(value, ref))

    def values_read(self, cache: Mapping[str, Any]) -> dict[str, Any]:
        """``{"/topic.path": value}`` for every leaf that can be read now (for traces and logs); an OnAny
        leaf (no path) reads its whole message: ``{"/topic": msg}``."""
        out: dict[str, Any] = {}
        for leaf in self.leaves():
            assert leaf.topic is not None
            msg = cache.get(leaf.topic.name)
            if msg is None:
                continue
            if not leaf.path:
                out[leaf.topic.name] = msg
                continue
            value = safe_reader(leaf.path)(msg)
            if value is not MISSING:
                out[field_label(leaf.topic.name, leaf.path)] = value
        return out

    # --- JSON -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The versioned JSON object of this condition (schema ``ros_sugar/condition``)."""
        return _condition_json.to_dict(self)

    def to_json(self) -> str:
        return J.dumps(self.to_dict(), f"condition {self}")

    @classmethod
    def from_dict(cls, data: Any, where: str = "condition") -> Condition:
        return _condition_json.from_dict(cls, data, where)

    @classmethod
    def from_json(cls, text: str | bytes) -> Condition:
        return cls.from_dict(J.loads(text, "condition"))


def is_stale(topic: Topic, received: Mapping[str, float] | None, now: float) -> bool:
    if received is None or topic.data_timeout is None:
        return False
    return now - received[topic.name] > topic.data_timeout
