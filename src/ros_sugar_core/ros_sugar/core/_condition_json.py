"""JSON form of conditions (schema ``ros_sugar/condition``, version 1). See docs/json-schema.md.

Loading never evaluates a string: operators are looked up in the fixed table, message types
resolve through the ament index (`ros_sugar.io.msg_types`), and every leaf is rebuilt through
the same validation as ``topic.msg.field < value``. Unknown and duplicate keys are refused.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .. import _json as J
from .._shown import shown
from ..errors import SerializationError, SugarError
from ..io.topic import Topic
from ..limits import MAX_DEPTH
from .operators import ConditionLogicOp

if TYPE_CHECKING:  # `Condition` passes itself in (`Condition.from_dict`): it is the module above this one
    from .condition import Condition

SCHEMA = "ros_sugar/condition"
VERSION = 1
_LOGICS = {op.value: op for op in ConditionLogicOp if op is not ConditionLogicOp.NONE}
_LEAF_KEYS = ("topic", "path", "op", "ref")
_NODE_KEYS = ("logic", "conditions")


def ref_as_json(ref: Any) -> Any:
    """A normalised reference in its JSON form: tuples as lists, a byte (``b"\\x01"``) as its int 0..255."""
    if isinstance(ref, tuple):
        return [ref_as_json(r) for r in ref]
    if isinstance(ref, bytes):  # normalize_value makes every octet bytes of length 1
        return ref[0]
    return ref


def tree_to_dict(cond: Condition) -> dict[str, Any]:
    if cond.is_leaf:
        assert cond.topic is not None
        node: dict[str, Any] = {"topic": cond.topic.name, "path": list(cond.path), "op": cond.operator}
        if cond.ref is not None:
            node["ref"] = ref_as_json(cond.ref)
        return node
    assert cond.logic is not None
    return {"logic": cond.logic.value, "conditions": [tree_to_dict(c) for c in cond.conditions]}


def to_dict(cond: Condition) -> dict[str, Any]:
    topics = {name: {k: v for k, v in t.to_dict().items() if k != "name"} for name, t in cond.topics().items()}
    return {"schema": SCHEMA, "version": VERSION, "topics": topics, "tree": tree_to_dict(cond)}


def _tree_from_dict(cls: type[Condition], node: Any, topics: dict[str, Topic], where: str, depth: int) -> Condition:
    if depth > MAX_DEPTH:
        raise SerializationError(f"{where}: condition tree deeper than {MAX_DEPTH} levels")
    node = J.mapping(node, where)
    if "logic" in node:
        node = J.record(node, where, _NODE_KEYS)
        logic_name = J.field(node, "logic", str, where)
        logic = _LOGICS.get(logic_name)
        if logic is None:
            raise SerializationError(f"{where}.logic: unknown logic {shown(logic_name)}; expected {', '.join(_LOGICS)}")
        subs = J.field(node, "conditions", list, where)
        children = tuple(_tree_from_dict(cls, c, topics, f"{where}.conditions[{i}]", depth + 1)
                         for i, c in enumerate(subs))
        try:
            return cls.compose(logic, children)
        except SugarError as exc:
            raise SerializationError(f"{where}: {exc}") from exc
    node = J.record(node, where, _LEAF_KEYS)
    topic_name = J.field(node, "topic", str, where)
    if topic_name not in topics:
        raise SerializationError(f"{where}.topic: '{topic_name}' is not declared in 'topics'")
    path = J.field(node, "path", list, where)
    for i, step in enumerate(path):
        if isinstance(step, bool) or not isinstance(step, (str, int)):
            raise SerializationError(f"{where}.path[{i}]: expected a field name or an int, got {shown(step)}")
    op = J.field(node, "op", str, where)
    try:
        return cls.leaf(topics[topic_name], tuple(path), op, node.get("ref"))
    except SugarError as exc:
        raise SerializationError(f"{where}: {exc}") from exc


def from_dict(cls: type[Condition], data: Any, where: str = "condition") -> Condition:
    data = J.record(data, where, (*J.HEADER, "topics", "tree"))
    J.schema(data, SCHEMA, VERSION, where)
    raw_topics = J.mapping(J.field(data, "topics", dict, where), f"{where}.topics")
    topics = {name: Topic.from_dict(t, f"{where}.topics[{shown(name)}]", name=name) for name, t in raw_topics.items()}
    return _tree_from_dict(cls, J.field(data, "tree", dict, where), topics, f"{where}.tree", 1)
