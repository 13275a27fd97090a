"""JSON form of conditions (schema ``ros_sugar/condition``, version 1). See docs/json-schema.md.

Loading never evaluates a string: operators are looked up in the fixed table, message types
are imported only as ``<pkg>.msg`` modules, and every leaf is rebuilt through the same
validation as ``topic.msg.field < value``.
"""

from __future__ import annotations

from typing import Any

from ..errors import SerializationError, SugarError
from ..io.qos import QoSConfig
from ..io.topic import Topic
from . import _json_fields as J
from .condition import Condition
from .operators import ConditionLogicOp

SCHEMA = "ros_sugar/condition"
VERSION = 1
MAX_DEPTH = 32


def _ref_to_json(ref: Any) -> Any:
    return [_ref_to_json(r) for r in ref] if isinstance(ref, tuple) else ref


def tree_to_dict(cond: Condition) -> dict[str, Any]:
    if cond.is_leaf:
        assert cond.topic is not None
        node: dict[str, Any] = {"topic": cond.topic.name, "path": list(cond.path), "op": cond.operator}
        if cond.ref is not None:
            node["ref"] = _ref_to_json(cond.ref)
        return node
    assert cond.logic is not None
    return {"logic": cond.logic.value, "conditions": [tree_to_dict(c) for c in cond.conditions]}


def to_dict(cond: Condition) -> dict[str, Any]:
    topics = {name: {k: v for k, v in t.to_dict().items() if k != "name"} for name, t in cond.topics().items()}
    return {"schema": SCHEMA, "version": VERSION, "topics": topics, "tree": tree_to_dict(cond)}


def topic_from_dict(name: str, data: Any, where: str) -> Topic:
    data = J.obj(data, where)
    qos = J.obj(J.field(data, "qos", dict, where, default={}), f"{where}.qos")
    try:
        qos_config = QoSConfig(
            history=J.field(qos, "history", str, f"{where}.qos", "keep_last"),
            depth=J.field(qos, "depth", int, f"{where}.qos", 10),
            reliability=J.field(qos, "reliability", str, f"{where}.qos", "reliable"),
            durability=J.field(qos, "durability", str, f"{where}.qos", "volatile"),
        )
        return Topic(name=name, msg_type=J.field(data, "msg_type", str, where), qos_profile=qos_config,
                     data_timeout=J.field(data, "data_timeout", (int, float, type(None)), where, 1.0))
    except SerializationError:
        raise
    except (SugarError, ValueError, TypeError) as exc:
        raise SerializationError(f"{where}: {exc}") from None


def _tree_from_dict(node: Any, topics: dict[str, Topic], where: str, depth: int) -> Condition:
    if depth > MAX_DEPTH:
        raise SerializationError(f"{where}: condition tree deeper than {MAX_DEPTH} levels")
    node = J.obj(node, where)
    if "logic" in node:
        logic_name = J.field(node, "logic", str, where)
        try:
            logic = ConditionLogicOp(logic_name)
        except ValueError:
            raise SerializationError(f"{where}.logic: unknown logic {logic_name!r}; expected and, or, not") from None
        subs = J.field(node, "conditions", list, where)
        children = tuple(_tree_from_dict(c, topics, f"{where}.conditions[{i}]", depth + 1)
                         for i, c in enumerate(subs))
        try:
            return Condition.compose(logic, children)
        except (SugarError, TypeError) as exc:
            raise SerializationError(f"{where}: {exc}") from None
    topic_name = J.field(node, "topic", str, where)
    if topic_name not in topics:
        raise SerializationError(f"{where}.topic: '{topic_name}' is not declared in 'topics'")
    path = J.field(node, "path", list, where)
    for i, step in enumerate(path):
        if isinstance(step, bool) or not isinstance(step, (str, int)):
            raise SerializationError(f"{where}.path[{i}]: expected a field name or an int, got {step!r}")
    op = J.field(node, "op", str, where)
    ref = node.get("ref")
    try:
        return Condition.leaf(topics[topic_name], tuple(path), op, ref)
    except (SugarError, AttributeError, TypeError, IndexError, ValueError) as exc:
        raise SerializationError(f"{where}: {exc}") from None


def from_dict(data: Any, where: str = "condition") -> Condition:
    data = J.obj(data, where)
    J.schema(data, SCHEMA, VERSION, where)
    raw_topics = J.obj(J.field(data, "topics", dict, where), f"{where}.topics")
    topics = {name: topic_from_dict(name, t, f"{where}.topics[{name!r}]") for name, t in raw_topics.items()}
    return _tree_from_dict(J.field(data, "tree", dict, where), topics, f"{where}.tree", 1)
