"""Findings of the JSON review (review2) that are the lead's to fix: moved here untouched from
test_review_json.py. They fail until the lead's fixes land (core/config.py, core/base_component.py,
ros_sugar_monitor)."""

from __future__ import annotations

import math
import threading
from types import SimpleNamespace
from typing import Any

import pytest

from ros_sugar.core import BaseComponentConfig
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import Backoff
from ros_sugar.errors import SugarError
from ros_sugar.utils import component_action

HUGE = 10**400  # a JSON integer of 401 digits: valid JSON, parsed by json as a Python int


def test_huge_int_component_config_raises_invalid_config() -> None:
    """BaseComponentConfig.from_dict({"loop_rate": 10**400}) and Backoff(initial=10**400): raw OverflowError."""
    with pytest.raises(SugarError):
        BaseComponentConfig.from_dict({"loop_rate": HUGE})
    with pytest.raises(SugarError):
        Backoff(initial=HUGE)


class _Target(BaseComponent):
    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.calls: list[Any] = []

    @component_action
    def count(self, n: Any = 0) -> bool:
        self.calls.append(n)
        return True


def test_execute_method_kwargs_deeper_than_max_depth_are_refused() -> None:
    """Action arguments are limited to MAX_DEPTH (32) levels, in Python and in JSON; a remote
    execute_method request (untrusted, over the ROS graph) passes 500 levels straight to the method."""
    from ros_sugar.core.base_component import _Refused

    comp = _Target("target")
    deep = '{"n": ' + "[" * 500 + "]" * 500 + "}"
    with pytest.raises(_Refused):
        call = comp._requested_call(SimpleNamespace(name="count", kwargs_json=deep))
        call()
    assert comp.calls == []


@pytest.mark.parametrize("config", [
    '{"loop_rate": 5.0, "loop_rate": 0.5}',  # duplicate key: last one wins silently
    '{"loop_rate": Infinity}',  # a non-JSON token: a step loop with period 0
    '{"loop_rate": NaN}',  # refused today, but by the validator, not by strict JSON
])
def test_component_executable_reads_config_as_strict_json(ros_domain: int, config: str) -> None:
    """`-p config:='<json>'`: `_make_component` parses with `json.loads` (no duplicate check, NaN /
    Infinity accepted) instead of ros_sugar._json.loads. Expected: InvalidConfig naming the problem."""
    component_exe = pytest.importorskip("ros_sugar_monitor.executables.component")
    import rclpy
    from rclpy.context import Context

    from ros_sugar.errors import InvalidConfig

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain,
               args=["component", "--ros-args", "-r", "__node:=review_cfg", "-p", f"config:='{config}'"])
    made = None
    try:
        with pytest.raises(InvalidConfig, match=r"duplicate|NaN|Infinity"):
            made = component_exe._make_component(context)
    finally:
        if made is not None:
            made.destroy_node()
        context.try_shutdown()


def test_action_timeout_beyond_threading_timeout_max_is_refused() -> None:
    """action_timeout=1e13 is accepted; destroy_node then raises OverflowError ("timestamp out of
    range for platform time_t") from `_transition_lock.acquire(timeout=...)`, as does every wait on it."""
    with pytest.raises(SugarError):
        BaseComponentConfig(action_timeout=1e13)
    assert threading.TIMEOUT_MAX < 1e13  # the reason


def test_infinite_rates_and_timeouts_are_refused() -> None:
    """loop_rate=inf passes `_positive` (a step loop with period 0: a busy loop)."""
    for field in ("loop_rate", "action_timeout", "step_timeout"):
        with pytest.raises(SugarError):
            BaseComponentConfig(**{field: math.inf})


def test_backoff_delay_never_overflows() -> None:
    """Backoff(factor=1e308).delay(3): raw OverflowError (34, 'Numerical result out of range') in the
    fallback tick; the cap max_delay is applied only after the power is computed."""
    assert Backoff(factor=1e308, max_delay=5.0).delay(3) == 5.0


def test_config_from_dict_with_non_string_keys_raises_invalid_config() -> None:
    """{1: 2, "x": 3}: sorted() of mixed keys raises a raw TypeError."""
    with pytest.raises(SugarError):
        BaseComponentConfig.from_dict({1: 2, "x": 3})
