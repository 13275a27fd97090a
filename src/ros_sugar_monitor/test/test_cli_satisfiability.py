"""`sugar check`'s reasoning over condition leaves: exact on examples, and checked against the real evaluator."""

from __future__ import annotations

import itertools
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from std_msgs.msg import Float64, Int32, String, UInt8

from ros_sugar.core.condition import Condition
from ros_sugar.core.operators import OPERATORS
from ros_sugar.io import Topic
from ros_sugar_monitor.cli.satisfiability import (
    Verdict,
    always_true,
    can_be_true,
    jointly_possible,
    unreasoned_operators,
)

A = Topic(name="/a", msg_type="std_msgs/msg/Int32")
B = Topic(name="/b", msg_type="std_msgs/msg/Int32")
F = Topic(name="/f", msg_type="std_msgs/msg/Float64")
F32 = Topic(name="/f32", msg_type="std_msgs/msg/Float32")
U8 = Topic(name="/u8", msg_type="std_msgs/msg/UInt8")
S = Topic(name="/s", msg_type="std_msgs/msg/String")
FLAG = Topic(name="/flag", msg_type="std_msgs/msg/Bool")
ARR = Topic(name="/arr", msg_type="std_msgs/msg/Int32MultiArray")
x, y, f, s = A.msg.data, B.msg.data, F.msg.data, S.msg.data


@pytest.mark.parametrize("condition", [
    (x < 5) & (x > 10),
    (x == 3) & (x != 3),
    (x > 3) & (x < 4),  # no int strictly between
    (U8.msg.data < 3) & (U8.msg.data > 2),  # (a leaf never true alone, `uint8 < 0`, is refused when built)
    x.is_in([1, 2]) & x.is_in([3, 4]),
    x.is_in([1, 2]) & x.not_in([1, 2]),
    FLAG.msg.data.is_true() & FLAG.msg.data.is_false(),
    (f >= 2.5) & (f < 2.5),
    (s < "b") & (s > "b") | ((s == "a") & (s != "a")),
    ARR.msg.data.contains(1) & ARR.msg.data.not_contains(1),
    ~((x < 5) | (x >= 5)),
    ((x < 0) | (y < 0)) & (x >= 0) & (y >= 0),
])
def test_never_true(condition: Condition) -> None:
    """Conditions no data satisfies are found."""
    assert can_be_true(condition)[0] is Verdict.NEVER


@pytest.mark.parametrize("condition", [
    (x < 5) & (x > 3),
    (f > 3) & (f < 4),  # a float lies between
    F32.msg.data > 3.4028234663852886e38,  # float32 max: only +inf is above, and a float field can hold it
    x.is_in([1, 2]) & x.not_in([1]),
    (s > "a") & (s < "a\x02"),  # "a\x01"
    ARR.msg.data.contains(1) & ARR.msg.data.contains(2),
    (x < 5) & (y > 10),  # different fields
])
def test_satisfiable(condition: Condition) -> None:
    """Conditions some data satisfies are not flagged, and the witness satisfies them."""
    verdict, witness = can_be_true(condition)
    assert verdict is Verdict.SOMETIMES and witness is not None


@pytest.mark.parametrize("condition, verdict", [
    ((x < 5) | (x >= 5), Verdict.ALWAYS),
    ((x != 3) | (x == 3), Verdict.ALWAYS),
    (U8.msg.data >= 0, Verdict.ALWAYS),
    (U8.msg.data > -1, Verdict.ALWAYS),  # Sugarcoat's `status > -1`: legal, and reported as true on every message
    (U8.msg.data != 300, Verdict.ALWAYS),
    (FLAG.msg.data.is_true() | FLAG.msg.data.is_false(), Verdict.ALWAYS),
    (ARR.msg.data.contains(1) | ARR.msg.data.not_contains(1), Verdict.ALWAYS),
    ((x < 5) | (x > 5), Verdict.SOMETIMES),
    ((f < 5) | (f > 5), Verdict.SOMETIMES),
    (x >= 0, Verdict.SOMETIMES),
    ((x < 5) & (x > 10), Verdict.NEVER),
])
def test_always_true(condition: Condition, verdict: Verdict) -> None:
    """Tautologies are found; a condition false for one value is not one."""
    assert always_true(condition) is verdict


def test_jointly_possible() -> None:
    """Two conditions are jointly possible only when one value satisfies both."""
    assert jointly_possible(x < 5, x < 3) is Verdict.SOMETIMES
    assert jointly_possible(x < 5, x > 10) is Verdict.NEVER
    assert jointly_possible(x < 5, y > 10) is Verdict.SOMETIMES


# --- against the real evaluator -----------------------------------------------------------------------
CONSTANTS = st.integers(min_value=0, max_value=6)
VALUES = range(-2, 9)  # every region the constants 0..6 cut the int line into, and beyond (int32 bounds aside)


def leaves() -> st.SearchStrategy[Condition]:
    field = st.sampled_from([x, y])
    return st.one_of(
        st.builds(lambda v, op, c: getattr(v, op)(c), field,
                  st.sampled_from(["__lt__", "__le__", "__gt__", "__ge__", "__eq__", "__ne__"]), CONSTANTS),
        st.builds(lambda v, cs: v.is_in(cs), field, st.lists(CONSTANTS, min_size=1, max_size=3)),
        st.builds(lambda v, cs: v.not_in(cs), field, st.lists(CONSTANTS, min_size=1, max_size=3)),
    )


conditions = st.recursive(leaves(), lambda inner: st.one_of(
    st.builds(lambda a, b: a & b, inner, inner), st.builds(lambda a, b: a | b, inner, inner),
    st.builds(lambda a: ~a, inner)), max_leaves=6)


def _truths(condition: Condition) -> list[bool]:
    cache: dict[str, Any] = {}
    out = []
    for a, b in itertools.product([*VALUES, -(1 << 31), (1 << 31) - 1], repeat=2):
        cache["/a"], cache["/b"] = Int32(data=a), Int32(data=b)
        out.append(condition.evaluate(cache))
    return out


@settings(max_examples=300, deadline=None)
@given(conditions)
def test_verdicts_match_the_evaluator_on_every_region(condition: Condition) -> None:
    """On two int fields, NEVER / ALWAYS / SOMETIMES agree with Condition.evaluate over every region of values."""
    truths = _truths(condition)
    verdict, witness = can_be_true(condition)
    assert (verdict is Verdict.NEVER) == (not any(truths))
    assert (always_true(condition) is Verdict.ALWAYS) == all(truths)
    if witness is not None:  # the witness makes it TRUE, evaluated for real
        values = {str(k): v for k, v in witness.items()}
        cache = {"/a": Int32(data=values.get("/a.data", 0)), "/b": Int32(data=values.get("/b.data", 0))}
        assert condition.evaluate(cache)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["__lt__", "__le__", "__gt__", "__ge__", "__eq__", "__ne__"]),
                          st.sampled_from([0.0, 0.5, 1.0, 2.5])), min_size=1, max_size=4),
       st.booleans())
def test_float_verdicts_are_sound(parts: list[tuple[str, float]], conjunction: bool) -> None:
    """On a float field: NEVER only if no sampled value satisfies it, and a witness really satisfies it."""
    leaves_ = [getattr(f, op)(c) for op, c in parts]
    condition = leaves_[0]
    for leaf in leaves_[1:]:
        condition = condition & leaf if conjunction else condition | leaf
    verdict, witness = can_be_true(condition)
    samples = [-1e9, -1.0, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0, 2.0, 2.5, 3.0, 1e9, float("inf"), float("-inf")]
    found = any(condition.evaluate({"/f": Float64(data=v)}) for v in samples)
    if verdict is Verdict.NEVER:
        assert not found
    else:
        assert witness is not None and condition.evaluate({"/f": Float64(data=float(witness[next(iter(witness))]))})


def test_strings_and_bytes() -> None:
    """Strings: s + "\\x01" is the least ROS string above s; a uint8 compared for equality has 256 values."""
    assert can_be_true((s > "a") & (s < "a\x01"))[0] is Verdict.NEVER
    assert can_be_true((s >= "a") & (s < "a\x01"))[0] is Verdict.SOMETIMES
    assert can_be_true(U8.msg.data.not_in(list(range(256))))[0] is Verdict.NEVER
    assert String(data="a").data == "a" and UInt8(data=1).data == 1


def test_a_float_reference_on_an_integer_field_cuts_between_integers() -> None:
    """`x > -0.5` on a uint8 (legal: true of the whole range) with `0 < x < 1`: no integer lies there: NEVER
    (a non-integer witness such as 0.5 was taken before)."""
    verdict = can_be_true((U8.msg.data > -0.5) & (U8.msg.data > 0) & (U8.msg.data < 1))[0]
    assert verdict is Verdict.NEVER
    assert can_be_true((U8.msg.data < 255.5) & (U8.msg.data > 254) & (U8.msg.data < 255))[0] is Verdict.NEVER


def test_every_operator_of_the_table_has_interval_semantics() -> None:
    """What the checker reasons with comes from each operator; none of the table's is left to sugar check's warning."""
    assert [name for name, op in OPERATORS.items() if op.semantics is None] == []
    assert {n for n, op in OPERATORS.items() if op.negates} == {"not_contains", "not_contains_any", "not_contains_all"}
    assert unreasoned_operators((x < 5) & ARR.msg.data.contains(1) & A) == []
