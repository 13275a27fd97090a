"""`MsgConditionBuilder`: ``topic.msg.pose.pose.position.x > 5.0`` builds a `Condition`.

Every attribute or index step is validated against the message definition as it is written,
so a typo fails where it is made, naming the step and the fields that do exist.
"""

from __future__ import annotations

from typing import Any

from ..errors import InvalidPathStep, InvalidType, UnknownField
from ..io.fields import FieldType, Kind, PathStep, child, field_label, read_path
from ..io.topic import Topic, plug_conditions
from .condition import Condition


class MsgConditionBuilder:
    """A path into a topic's message; comparison operators and methods turn it into a Condition."""

    __slots__ = ("_field", "_path", "_topic")

    def __init__(self, topic: Topic, path: tuple[PathStep, ...], field: FieldType) -> None:
        self._topic = topic
        self._path = path
        self._field = field

    # --- path -----------------------------------------------------------------------------
    def _step(self, step: PathStep) -> MsgConditionBuilder:
        path = (*self._path, step)
        where = f"'{field_label(self._topic.name, path)}' ({self._topic.type_name})"
        return MsgConditionBuilder(self._topic, path, child(self._field, step, where))

    def __getattr__(self, name: str) -> MsgConditionBuilder:
        if name.startswith("__"):
            raise UnknownField(name)
        if name == "length" and self._field.kind in (Kind.SEQUENCE, Kind.STRING):
            # Sugarcoat's downstream docs teach `labels.length() > 0`: refused, naming Sugar's spelling
            raise UnknownField(f"'{field_label(self._topic.name, self._path)}': `.length()` is not a Sugar "
                               "condition; compare the value itself: `!= []` (or `!= \"\"`) for non-empty, "
                               "`[i]` for an element, `.contains(x)` for a member")
        return self._step(name)

    def __getitem__(self, step: int | str) -> MsgConditionBuilder:
        """``[0]`` indexes a sequence; ``["name"]`` reads a field whose name a method of this class shadows."""
        if isinstance(step, bool) or not isinstance(step, (int, str)):
            raise InvalidPathStep(f"{self!r}: an index must be an int index (or a field name), got {step!r}")
        return self._step(step)

    @property
    def topic(self) -> Topic:
        return self._topic

    @property
    def path(self) -> tuple[PathStep, ...]:
        return self._path

    @property
    def field_type(self) -> FieldType:
        return self._field

    def read(self, msg: Any) -> Any:
        """The value at this path in `msg` (a message of the topic's type)."""
        return read_path(msg, self._path)

    def __repr__(self) -> str:
        return f"<{field_label(self._topic.name, self._path)}: {self._field.ros_name}>"

    def __bool__(self) -> bool:
        raise InvalidType(f"{self!r} is a message field, not a condition: compare it (e.g. `< 10`) first")

    def __iter__(self) -> Any:
        raise InvalidType(f"{self!r} is a message field, not iterable: index it (field[0]) or use .contains_*()")

    def __contains__(self, item: Any) -> bool:
        raise InvalidType(f"{self!r}: write field.contains(x) or field.is_in([...]) instead of `in`")

    # --- conditions -----------------------------------------------------------------------
    def _leaf(self, operator: str, ref: Any = None) -> Condition:
        return Condition.leaf(self._topic, self._path, operator, ref)

    def __eq__(self, other: Any) -> Condition:  # type: ignore[override]
        return self._leaf("eq", other)

    def __ne__(self, other: Any) -> Condition:  # type: ignore[override]
        return self._leaf("ne", other)

    def __lt__(self, other: Any) -> Condition:
        return self._leaf("lt", other)

    def __le__(self, other: Any) -> Condition:
        return self._leaf("le", other)

    def __gt__(self, other: Any) -> Condition:
        return self._leaf("gt", other)

    def __ge__(self, other: Any) -> Condition:
        return self._leaf("ge", other)

    __hash__ = None  # type: ignore[assignment]

    def is_in(self, values: Any) -> Condition:
        """The field's value is one of `values`."""
        return self._leaf("is_in", values)

    def not_in(self, values: Any) -> Condition:
        return self._leaf("not_in", values)

    def contains(self, value: Any) -> Condition:
        """The sequence holds `value` (or the string holds the substring)."""
        return self._leaf("contains", value)

    def not_contains(self, value: Any) -> Condition:
        return self._leaf("not_contains", value)

    def contains_any(self, values: Any) -> Condition:
        return self._leaf("contains_any", values)

    def contains_all(self, values: Any) -> Condition:
        return self._leaf("contains_all", values)

    def not_contains_any(self, values: Any) -> Condition:
        return self._leaf("not_contains_any", values)

    def not_contains_all(self, values: Any) -> Condition:
        return self._leaf("not_contains_all", values)

    def is_true(self) -> Condition:
        return self._leaf("is_true")

    def is_false(self) -> Condition:
        return self._leaf("is_false")


def _root(topic: Topic) -> MsgConditionBuilder:
    return MsgConditionBuilder(topic, (), topic.field_type)


def _on_any(topic: Topic) -> Condition:
    return Condition.leaf(topic, (), "any")


plug_conditions(msg=_root, any=_on_any)  # topic.msg and topic.any() (io cannot import this layer above it)
