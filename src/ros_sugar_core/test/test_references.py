"""References that can never match their field are refused when built and when loaded, naming the field."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from ros_sugar.core import Condition
from ros_sugar.errors import InvalidIndex, InvalidReference, SerializationError, SugarError
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32, Float64, LaserScan

INT_TYPES = [("Int8", -128, 127), ("UInt8", 0, 255), ("Int16", -(2**15), 2**15 - 1), ("UInt16", 0, 2**16 - 1),
             ("Int32", -(2**31), 2**31 - 1), ("UInt32", 0, 2**32 - 1), ("Int64", -(2**63), 2**63 - 1),
             ("UInt64", 0, 2**64 - 1)]
f32 = Topic(name="/f32", msg_type=Float32)
f64 = Topic(name="/f64", msg_type=Float64)
i32 = Topic(name="/i32", msg_type="std_msgs/msg/Int32")
scan = Topic(name="/scan", msg_type=LaserScan)
text = Topic(name="/text", msg_type="std_msgs/msg/String")


@pytest.mark.parametrize(("type_name", "low", "high"), INT_TYPES, ids=[t[0] for t in INT_TYPES])
def test_an_integer_comparison_that_can_never_be_true_is_refused(type_name: str, low: int, high: int) -> None:
    """Each integer type: both ends of its range accepted; a comparison no value of the range makes true
    (`< low`, `> high`, `== high + 1`, `<= low - 1`) refused, naming the range."""
    topic = Topic(name="/n", msg_type=f"std_msgs/msg/{type_name}")
    assert (topic.msg.data == low).ref == low and (topic.msg.data >= high).ref == high
    for never in (lambda: topic.msg.data < low, lambda: topic.msg.data > high, lambda: topic.msg.data == high + 1,
                  lambda: topic.msg.data <= low - 1):
        with pytest.raises(InvalidReference, match=rf"'/n.data': '.*' can never be true: the field is "
                                                   rf"{type_name.lower()}, within \[{low}, {high}\]"):
            never()


@pytest.mark.parametrize(("type_name", "low", "high"), INT_TYPES, ids=[t[0] for t in INT_TYPES])
def test_an_integer_comparison_true_of_the_whole_range_is_legal(type_name: str, low: int, high: int) -> None:
    """`> low - 1`, `<= high + 1`, `!= high + 1` (Sugarcoat's `status > -1` on a uint8): legal, the reference
    kept as written, true on every value of the range, in both evaluators and through JSON."""
    import std_msgs.msg

    msg_class = getattr(std_msgs.msg, type_name)
    topic = Topic(name="/n", msg_type=msg_class)
    for cond in (topic.msg.data > low - 1, topic.msg.data <= high + 1, topic.msg.data != high + 1,
                 topic.msg.data >= low - 1.5):
        assert cond.ref in (low - 1, high + 1, low - 1.5)
        again = Condition.from_json(cond.to_json())
        for value in (low, high):
            cache = {"/n": msg_class(data=value)}
            assert cond.evaluate(cache) and cond.interpret(cache, None, 0.0) and again.evaluate(cache)


@pytest.mark.parametrize(("build", "fragment"), [
    (lambda: i32.msg.data == 2.5, "reference 2.5 (float) is not an integer"),
    (lambda: i32.msg.data < float("inf"), "is not an integer"),
    (lambda: i32.msg.data.is_in([1, 2**40]), "not within the range of int32"),
    (lambda: f32.msg.data < math.nan, "is not a number (NaN never compares"),
    (lambda: f64.msg.data == math.nan, "NaN"),
    (lambda: f64.msg.data < math.inf, "is not a finite number"),
    (lambda: f32.msg.data < 1e39, "is not within the range of a float32"),
    (lambda: f32.msg.data < 10**400, "is not within the range of a float64"),
    (lambda: f64.msg.data < 10**400, "is not within the range of a float64"),
    (lambda: f64.msg.data < -(10**5000), "reference <int of 5001 digits> (int) is not within the range"),
    (lambda: i32.msg.data.is_in([1, 10**5000]), "reference <int of 5001 digits> (int) is not within the range"),
    (lambda: scan.msg.ranges.contains(3.5e38), "within the range of a float32"),
    (lambda: scan.msg.ranges == [1.0, math.nan], "NaN"),
    (lambda: text.msg.data == "\ud800", "is a lone surrogate: not UTF-8 text"),  # a received str never is
    (lambda: text.msg.data.is_in(["a", "b\0"]), "a ROS string ends at the first NUL"),
    (lambda: text.msg.data.contains("\udfff"), "is not a substring a message can carry"),
])
def test_references_that_can_never_match_are_refused(build: Any, fragment: str) -> None:
    """NaN, out-of-range ints, non-integral floats on int fields, beyond float32/float64, strings no message
    carries: InvalidReference."""
    with pytest.raises(InvalidReference, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        build()


def test_integral_float_on_an_integer_field_becomes_that_int() -> None:
    """3.0 on an int32 field is the int 3 (it serializes as 3)."""
    cond = i32.msg.data == 3.0
    assert cond.ref == 3 and isinstance(cond.ref, int)


def test_float32_edge_of_range_is_accepted_and_rounded() -> None:
    """The largest float32 is a valid reference on a float32 field (no silent inf)."""
    cond = f32.msg.data < 3.4028234663852886e38
    assert math.isfinite(cond.ref)


def test_index_beyond_int64_is_refused_in_python_and_in_json() -> None:
    """scan.msg.ranges[2**63] can never be valid: InvalidIndex naming the step, also from JSON."""
    with pytest.raises(InvalidIndex, match=r"index \[9223372036854775808\] is beyond int64"):
        scan.msg.ranges[2**63]
    with pytest.raises(InvalidIndex, match=r"index \[<int of 5001 digits>\] is beyond int64"):
        scan.msg.ranges[10**5000]  # (str() of it raises ValueError past 4300 digits)
    data = json.loads((scan.msg.ranges[0] < 1.0).to_json())
    data["tree"]["path"] = ["ranges", 2**64]
    with pytest.raises(SerializationError, match=r"condition.tree: .*beyond int64"):
        Condition.from_json(json.dumps(data))


def _leaf_json(ref_text: str) -> str:
    text = (f32.msg.data < 1.0).to_json()
    return text.replace('"ref":1.0', f'"ref":{ref_text}')


@pytest.mark.parametrize(("ref_text", "fragment"), [
    ("1" + "0" * 400, "condition.tree: '/f32.data': field is float; reference 1000"),
    ("1e400", "malformed JSON (number 1e400 is beyond the range of a float)"),
    ("NaN", "NaN is not a JSON number"),
    ("Infinity", "Infinity is not a JSON number"),
    ("-Infinity", "-Infinity is not a JSON number"),
    ("1e39", "within the range of a float32"),
])
def test_json_references_beyond_range_are_refused_cleanly(ref_text: str, fragment: str) -> None:
    """Huge numbers and NaN/Infinity tokens give a SerializationError, never an OverflowError or a silent inf."""
    with pytest.raises(SerializationError) as err:
        Condition.from_json(_leaf_json(ref_text))
    assert fragment in str(err.value)


def test_python_huge_reference_is_a_sugar_error_not_overflow() -> None:
    """battery.msg.data < 10**400 raises a SugarError naming the field (the cause is kept)."""
    with pytest.raises(SugarError, match=r"'/f32\.data'") as err:
        f32.msg.data < 10**400  # noqa: B015
    assert isinstance(err.value.__cause__, SugarError)


def test_a_huge_integer_reference_is_judged_not_crashed_on() -> None:
    """10**400 on a uint8: `>` can never be true (refused as such), `<` is true of every value (legal); no
    OverflowError from turning it into a float."""
    u8 = Topic(name="/u8", msg_type="std_msgs/msg/UInt8")
    with pytest.raises(InvalidReference, match="can never be true"):
        u8.msg.data > 10**400  # noqa: B015
    assert (u8.msg.data < 10**400).ref == 10**400
