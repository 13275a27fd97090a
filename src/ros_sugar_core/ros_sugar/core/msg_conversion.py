"""An action parameter typed with another message type than its topic's: where the conversion is found.

`converted_field(topic, target)` gives the argument an action reads, or says why there is none:

1. A field of the topic's message (at any depth, outside sequences) whose type is `target`, if
   exactly one: ``nav_msgs/Odometry`` -> ``geometry_msgs/Pose`` is ``odom.msg.pose.pose``.
2. Else a `target` built from the message's fields found by name and kind, every field of
   `target` found (recursively for message fields) and able to hold every value of its source
   (no narrowing: ``Float32`` -> ``Float64`` copies ``data``; ``Int64`` -> ``UInt8`` is refused).
3. Else refused, naming the fields not found and what can be passed instead.
"""

from __future__ import annotations

from typing import Any

from ..errors import InvalidAction
from ..io.fields import FieldType, Kind, field_names
from ..io.topic import Topic
from .condition_builder import MsgConditionBuilder

__all__ = ["ConvertedField", "built", "converted_field"]

_MAX_DEPTH = 6  # levels searched for a field of the target type

Plan = dict[str, Any]  # field name -> None (copied) or the Plan of a message field (built)


class ConvertedField(MsgConditionBuilder):
    """A topic path whose value is built into `target` by `plan` when read."""

    __slots__ = ("_plan", "target")

    def __init__(self, builder: MsgConditionBuilder, target: type, plan: Plan) -> None:
        super().__init__(builder.topic, builder.path, builder.field_type)
        self.target = target
        self._plan = plan

    def read(self, msg: Any) -> Any:
        return _build(super().read(msg), self.target, self._plan)

    def __repr__(self) -> str:
        return f"{super().__repr__()} as {self.target.__name__}"


def _build(source: Any, target: type, plan: Plan) -> Any:
    out = target()
    for name, sub in plan.items():
        value = getattr(source, name)
        setattr(out, name, value if sub is None else _build(value, type(getattr(out, name)), sub))
    return out


def _fields(builder: MsgConditionBuilder) -> dict[str, MsgConditionBuilder]:
    cls = builder.field_type.msg_class
    return {} if cls is None else {name: builder[name] for name in field_names(cls)}


def _paths_of_type(builder: MsgConditionBuilder, target: type, depth: int = 0) -> list[MsgConditionBuilder]:
    found = []
    for sub in _fields(builder).values():
        if sub.field_type.kind is Kind.MESSAGE and depth < _MAX_DEPTH:
            found += [sub] if sub.field_type.msg_class is target else _paths_of_type(sub, target, depth + 1)
    return found


def _plan(source: MsgConditionBuilder, target: type, missing: list[str], prefix: str = "") -> Plan:
    """How to build `target` from `source`'s fields; the names not found go into `missing`."""
    have = _fields(source)
    plan: Plan = {}
    for name, wanted in _fields(Topic(name="/conversion", msg_type=target).msg).items():
        want, got = wanted.field_type, have.get(name)
        if got is None or got.field_type.kind is not want.kind:
            missing.append(prefix + name)
        elif want.kind is Kind.MESSAGE:
            assert want.msg_class is not None
            plan[name] = None if got.field_type.msg_class is want.msg_class else \
                _plan(got, want.msg_class, missing, f"{prefix}{name}.")
        elif not _fits(got.field_type, want):
            missing.append(prefix + name)
        else:
            plan[name] = None
    return plan


def _fits(got: FieldType, want: FieldType) -> bool:
    """Every value a field of type `got` can hold is one of `want` (no narrowing: int64 -> uint8 would wrap,
    float64 -> float32 overflow, a longer list not fit)."""
    if got.kind is not want.kind:
        return False
    if want.kind is Kind.INT:
        lo, hi = got.int_range or (-(1 << 63), (1 << 64) - 1)
        wlo, whi = want.int_range or (-(1 << 63), (1 << 64) - 1)
        return wlo <= lo and hi <= whi
    if want.kind is Kind.FLOAT:
        return not want.float32 or got.float32
    if want.kind in (Kind.STRING, Kind.SEQUENCE):
        if want.size is not None and got.size != want.size:
            return False
        longest = got.size if got.size is not None else got.max_size
        if want.max_size is not None and (longest is None or longest > want.max_size):
            return False
    if want.kind is Kind.SEQUENCE:
        if want.element is None or got.element is None:
            return False
        if want.element.kind is Kind.MESSAGE:
            return got.element.msg_class is want.element.msg_class
        return _fits(got.element, want.element)
    return True


def converted_field(topic: Topic, target: type, where: str) -> MsgConditionBuilder:
    """The argument of type `target` read from `topic` (module doc), or InvalidAction naming why not."""
    if target is topic.msg_type:
        return topic.msg
    paths = _paths_of_type(topic.msg, target)
    label = _label(target)
    if len(paths) == 1:
        return paths[0]
    if len(paths) > 1:
        shown = ", ".join(repr(p) for p in paths)
        raise InvalidAction(f"{where} expects {label}: {topic.type_name} has several fields of that type ({shown}): "
                            f"ambiguous; pass one in kwargs")
    return built(topic.msg, target, where)


def built(builder: MsgConditionBuilder, target: type, where: str) -> ConvertedField:
    """`builder`'s value built into a `target` from its fields by name and kind (rule 2), or InvalidAction."""
    missing: list[str] = []
    plan = _plan(builder, target, missing)
    if not missing:
        return ConvertedField(builder, target, plan)
    source = builder.field_type
    names = field_names(source.msg_class) if source.msg_class is not None else []
    raise InvalidAction(f"{where} expects {_label(target)}: no conversion from {source.ros_name} (the fields "
                        f"{', '.join(missing)} are not found in it by name and type; its fields are "
                        f"{', '.join(names) or 'none'}); pass an argument in kwargs")


def _label(cls: type) -> str:
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"
