"""Every operator of the fixed table, on scalars, strings, bools and arrays, both evaluators."""

from __future__ import annotations

import array
from typing import Any

import pytest
from _truth import truth
from nav_msgs.msg import Odometry as RosOdometry
from sensor_msgs.msg import LaserScan as RosLaserScan
from std_msgs.msg import Bool as RosBool
from std_msgs.msg import Float32 as RosFloat32
from std_msgs.msg import Int32 as RosInt32
from std_msgs.msg import String as RosString

from ros_sugar.core import Condition
from ros_sugar.core.operators import OPERATORS
from ros_sugar.errors import InvalidCondition, InvalidReference
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Bool, Float32, Int32, LaserScan, Odometry, String

f32 = Topic(name="/f", msg_type=Float32)
i32 = Topic(name="/i", msg_type=Int32)
txt = Topic(name="/s", msg_type=String)
flag = Topic(name="/b", msg_type=Bool)
scan = Topic(name="/scan", msg_type=LaserScan)
odom = Topic(name="/odom", msg_type=Odometry)


def _on(topic: Topic, msg: Any) -> dict[str, Any]:
    return {topic.name: msg}


AS_RECEIVED_0_1 = array.array("f", [0.1])[0]

SCALAR_CASES = [
    # (condition, message, expected)
    (f32.msg.data == 2.5, RosFloat32(data=2.5), True),
    (f32.msg.data == 2.5, RosFloat32(data=2.0), False),
    (f32.msg.data != 2.5, RosFloat32(data=2.0), True),
    (f32.msg.data != 2.5, RosFloat32(data=2.5), False),
    (f32.msg.data < 10, RosFloat32(data=9.5), True),
    (f32.msg.data < 10, RosFloat32(data=10.0), False),
    (f32.msg.data <= 10, RosFloat32(data=10.0), True),
    (f32.msg.data <= 10, RosFloat32(data=10.5), False),
    (f32.msg.data > 10, RosFloat32(data=10.5), True),
    (f32.msg.data > 10, RosFloat32(data=10.0), False),
    (f32.msg.data >= 10, RosFloat32(data=10.0), True),
    (f32.msg.data >= 10, RosFloat32(data=9.0), False),
    # a float32 field arrives rounded to single precision; the reference is rounded the same way
    (f32.msg.data == 0.1, RosFloat32(data=AS_RECEIVED_0_1), True),
    (f32.msg.data <= 0.1, RosFloat32(data=AS_RECEIVED_0_1), True),
    (f32.msg.data.is_in([1.0, 2.0]), RosFloat32(data=2.0), True),
    (f32.msg.data.is_in([1.0, 2.0]), RosFloat32(data=3.0), False),
    (f32.msg.data.not_in([1.0, 2.0]), RosFloat32(data=3.0), True),
    (f32.msg.data.not_in([1.0, 2.0]), RosFloat32(data=1.0), False),
    (i32.msg.data == 3, RosInt32(data=3), True),
    (i32.msg.data < 3.0, RosInt32(data=2), True),  # an integral float on an int field is that int
    (i32.msg.data > -1, RosInt32(data=-2), False),
    (i32.msg.data.is_in({1, 2, 3}), RosInt32(data=3), True),
    (i32.msg.data.not_in((1, 2, 3)), RosInt32(data=3), False),
    (txt.msg.data == "ok", RosString(data="ok"), True),
    (txt.msg.data != "ok", RosString(data="ok"), False),
    (txt.msg.data < "b", RosString(data="a"), True),
    (txt.msg.data >= "b", RosString(data="a"), False),
    (txt.msg.data.is_in(["idle", "busy"]), RosString(data="busy"), True),
    (txt.msg.data.not_in(["idle", "busy"]), RosString(data="busy"), False),
    (txt.msg.data.contains("err"), RosString(data="an error"), True),
    (txt.msg.data.contains("err"), RosString(data="fine"), False),
    (txt.msg.data.not_contains("err"), RosString(data="fine"), True),
    (txt.msg.data.contains_any(["warn", "err"]), RosString(data="error"), True),
    (txt.msg.data.contains_any(["warn", "err"]), RosString(data="ok"), False),
    (txt.msg.data.contains_all(["a", "b", "c"]), RosString(data="cab"), True),
    (txt.msg.data.contains_all(["a", "b", "c"]), RosString(data="ab"), False),
    (txt.msg.data.not_contains_any(["x", "y"]), RosString(data="ab"), True),
    (txt.msg.data.not_contains_all(["a", "z"]), RosString(data="ab"), True),
    (txt.msg.data.not_contains_all(["a", "b"]), RosString(data="ab"), False),
    (flag.msg.data.is_true(), RosBool(data=True), True),
    (flag.msg.data.is_true(), RosBool(data=False), False),
    (flag.msg.data.is_false(), RosBool(data=False), True),
    (flag.msg.data.is_false(), RosBool(data=True), False),
    (flag.msg.data == True, RosBool(data=True), True),  # noqa: E712
    (flag.msg.data != False, RosBool(data=False), False),  # noqa: E712
]


@pytest.mark.parametrize(("cond", "msg", "expected"), SCALAR_CASES, ids=[str(c[0]) for c in SCALAR_CASES])
def test_scalar_operators(cond: Condition, msg: Any, expected: bool) -> None:
    """Each operator gives the expected truth on scalar, string and bool fields."""
    assert cond.topic is not None
    assert truth(cond, _on(cond.topic, msg)) is expected


RANGES = [float(i) for i in range(720)]

ARRAY_CASES = [
    (scan.msg.ranges.contains(3.0), RANGES, True),
    (scan.msg.ranges.contains(3.5), RANGES, False),
    (scan.msg.ranges.contains(3.0), [], False),
    (scan.msg.ranges.not_contains_all([3.0]), [], True),
    (scan.msg.ranges.not_contains(3.5), RANGES, True),
    (scan.msg.ranges.contains_any([1000.0, 5.0]), RANGES, True),
    (scan.msg.ranges.contains_any([1000.0, 2000.0, 3000.0]), RANGES, False),
    (scan.msg.ranges.contains_any([1000.0, 2000.0, 719.0]), RANGES, True),
    (scan.msg.ranges.contains_all([1.0, 2.0]), RANGES, True),
    (scan.msg.ranges.contains_all([1.0, 2.0, 3.0, 719.0]), RANGES, True),
    (scan.msg.ranges.contains_all([1.0, 2.0, 3.0, 720.0]), RANGES, False),
    (scan.msg.ranges.not_contains_any([-1.0, -2.0, -3.0]), RANGES, True),
    (scan.msg.ranges.not_contains_all([1.0, -2.0, 3.0]), RANGES, True),
    (scan.msg.ranges.not_contains_all([1.0, 2.0, 3.0]), RANGES, False),
    (scan.msg.ranges == [1.0, 2.0], [1.0, 2.0], True),  # array.array against a list
    (scan.msg.ranges == [1.0, 2.0], [1.0, 2.0, 3.0], False),
    (scan.msg.ranges != [1.0, 2.0], [1.0, 3.0], True),
    (scan.msg.ranges.contains(0.1), [0.1], True),  # float32 element rounding
    (scan.msg.ranges[0] >= 0.0, RANGES, True),
    (scan.msg.ranges[-1] == 719, RANGES, True),
]


@pytest.mark.parametrize(("cond", "ranges", "expected"), ARRAY_CASES, ids=[str(c[0]) for c in ARRAY_CASES])
def test_array_operators(cond: Condition, ranges: list[float], expected: bool) -> None:
    """Sequence operators work on LaserScan.ranges (an array.array of float32)."""
    msg = RosLaserScan(ranges=ranges)
    assert isinstance(msg.ranges, array.array)
    assert truth(cond, {"/scan": msg}) is expected


def test_numpy_fixed_array_operators() -> None:
    """Operators on a float64[36] (numpy) field: contains, equality, element comparison."""
    msg = RosOdometry()
    msg.pose.covariance[4] = 7.0
    cov = odom.msg.pose.covariance
    cache = {"/odom": msg}
    assert truth(cov.contains(7.0), cache) is True
    assert truth(cov.contains_all([0.0, 7.0, 0.0]), cache) is True
    assert truth(cov.contains_any([1.0, 2.0, 3.0]), cache) is False
    assert truth(cov == [0.0] * 4 + [7.0] + [0.0] * 31, cache) is True
    assert truth(cov[4].is_in([7.0, 8.0]), cache) is True


def test_every_operator_is_covered() -> None:
    """The cases above exercise every operator of the table except OnAny ('any', tested with events)."""
    used = {c[0].operator for c in SCALAR_CASES + ARRAY_CASES}
    assert used | {"any"} == set(OPERATORS)


@pytest.mark.parametrize(("build", "error", "fragment"), [
    (lambda: f32.msg.data < "10", InvalidReference, "field is float; reference '10' (str) is not a number"),
    (lambda: f32.msg.data == True, InvalidReference, "not a number"),  # noqa: E712
    (lambda: i32.msg.data == None, InvalidReference, "not a number"),  # noqa: E711
    (lambda: txt.msg.data == 3, InvalidReference, "is not a str"),
    (lambda: flag.msg.data == 1, InvalidReference, "is not a bool"),
    (lambda: flag.msg.data < True, InvalidCondition, "operator 'lt' does not apply to boolean"),
    (lambda: f32.msg.data.contains(1.0), InvalidCondition, "operator 'contains' does not apply to float"),
    (lambda: f32.msg.data.is_true(), InvalidCondition, "does not apply to float"),
    (lambda: f32.msg.data.is_in(3.0), InvalidReference, "not a list of values"),
    (lambda: f32.msg.data.is_in([]), InvalidCondition, "list of reference values is empty"),
    (lambda: f32.msg.data.is_in([1.0, "x"]), InvalidReference, "'x'"),
    (lambda: scan.msg.ranges.contains("x"), InvalidReference, "not a number"),
    (lambda: scan.msg.ranges.contains_all(1.0), InvalidReference, "not a list"),
    (lambda: scan.msg.ranges == 1.0, InvalidReference, "not a list of float"),
    (lambda: scan.msg.ranges < [1.0], InvalidCondition, "does not apply"),
    (lambda: txt.msg.data.contains(1), InvalidReference, "substring"),
    (lambda: odom.msg.pose.covariance == [0.0], InvalidReference, "a list of 36 values"),
    (lambda: Condition.leaf(f32, ("data",), "approx", 1.0), InvalidCondition, "unknown operator 'approx'"),
])
def test_bad_references_and_operators_are_clear_errors(build: Any, error: type, fragment: str) -> None:
    """A wrong reference type or an inapplicable operator names the field, the value and what was expected."""
    with pytest.raises(error, match=None) as err:
        build()
    assert fragment in str(err.value)


def test_reference_errors_are_typeerrors_and_operator_errors_valueerrors() -> None:
    """InvalidReference is a TypeError, InvalidCondition a ValueError (plus SugarError)."""
    with pytest.raises(TypeError):
        _ = f32.msg.data < "x"
    with pytest.raises(ValueError):
        _ = f32.msg.data.contains(1.0)
