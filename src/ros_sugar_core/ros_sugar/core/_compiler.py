"""Compile a condition tree into one Python function, for evaluation at close to hand-written speed.

The source text is built only from this module's own templates, the operator table's
expressions, validated field names (identifiers from the message definition) and int
indices; every user value (topic names, references, timeouts) is bound as a constant in the
function's namespace, never spelled into the source. Trees too large to compile fall back to
the tree-walking evaluator, which the compiled function agrees with (the tests check both).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ..io.fields import MISSING, safe_reader
from .operators import ConditionLogicOp, implementation

if TYPE_CHECKING:
    from .condition import Condition, Evaluator

MAX_COMPILED_LEAVES = 256
MAX_COMPILED_DEPTH = 24


class _Emitter:
    def __init__(self) -> None:
        self.namespace: dict[str, Any] = {"MISSING": MISSING}
        self._ids = itertools.count()

    def bind(self, prefix: str, value: Any) -> str:
        name = f"{prefix}{next(self._ids)}"
        self.namespace[name] = value
        return name

    def temp(self) -> str:
        return f"a{next(self._ids)}"

    def leaf(self, cond: Condition) -> str:
        assert cond.topic is not None
        topic = cond.topic
        t = self.bind("t", topic.name)
        m = self.temp()
        absent = f"({m} := msgs.get({t})) is None"
        if topic.data_timeout is not None:
            d = self.bind("d", topic.data_timeout)
            absent += f" or (times is not None and now - times[{t}] > {d})"
        op = cond.op
        if op.name == "any":
            return f"(None if {absent} else True)"
        field = cond.field
        indexed = any(isinstance(step, int) for step in cond.path)
        if indexed:
            g = self.bind("g", safe_reader(cond.path))
            value = self.temp()
            read = f"({value} := {g}({m})) is MISSING"
        else:
            value = m + "".join(f".{step}" for step in cond.path)
        func, ref = implementation(op, field, cond.ref)
        r = self.bind("r", ref)
        if func is None:
            assert op.expr is not None
            test = op.expr.format(v=value, r=r)
            if field.numpy:
                test = f"bool({test})"
        else:
            test = f"{self.bind('f', func)}({value}, {r})"
        if indexed:
            test = f"(None if {read} else {test})"
        return f"(None if {absent} else {test})"

    def node(self, cond: Condition) -> str:
        if cond.is_leaf:
            return self.leaf(cond)
        if cond.logic is ConditionLogicOp.NOT:
            a = self.temp()
            return f"(None if ({a} := {self.node(cond.conditions[0])}) is None else not {a})"
        # AND: the first False decides (later parts are not evaluated); else any None -> None; else True.
        dominant = "False" if cond.logic is ConditionLogicOp.AND else "True"
        other = "True" if dominant == "False" else "False"
        temps = [self.temp() for _ in cond.conditions]
        tail = f"(None if ({' or '.join(f'{a} is None' for a in temps)}) else {other})"
        expr = tail
        for a, sub in reversed(list(zip(temps, cond.conditions))):
            expr = f"({dominant} if ({a} := {self.node(sub)}) is {dominant} else {expr})"
        return expr


def interpreted(cond: Condition) -> Evaluator:
    def evaluate(msgs: Mapping[str, Any], times: Mapping[str, float] | None, now: float) -> bool | None:
        return cond.interpret(msgs, times, now)

    return evaluate


def compile_condition(cond: Condition) -> Evaluator:
    """A function (messages, receive times or None, now) -> True / False / None."""
    if cond.depth() > MAX_COMPILED_DEPTH or sum(1 for _ in cond.leaves()) > MAX_COMPILED_LEAVES:
        return interpreted(cond)
    emitter = _Emitter()
    try:
        body = emitter.node(cond)
        source = f"def evaluate(msgs, times, now):\n    return {body}\n"
        exec(compile(source, "<ros_sugar condition>", "exec"), emitter.namespace)
    except (SyntaxError, RecursionError, MemoryError):  # parser limits: fall back, same semantics
        return interpreted(cond)
    compiled: Evaluator = emitter.namespace["evaluate"]
    return compiled
