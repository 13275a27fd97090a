"""Helpers of the component tests: a fast config, a running component with its status recorded, a caller."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

from rclpy.context import Context
from rclpy.node import Node

from ros_sugar.core import Backoff, BaseComponentConfig
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import RecoveryPolicy
from ros_sugar.testing import Recorder, ServiceCaller, Spinning, wait_for
from ros_sugar_msgs.msg import ComponentStatus
from ros_sugar_msgs.srv import ExecuteMethod

QUICK_RECOVERY = RecoveryPolicy(verify_for=0.1, episode_backoff=Backoff(initial=0.01, factor=2.0, max_delay=0.05),
                                max_episodes=10_000)  # a real window, short; no intensity limit in the way
FAST = BaseComponentConfig(loop_rate=50, status_rate=20, heartbeat_timeout=0.5,
                           fallback_backoff=Backoff(initial=0.01, factor=2.0, max_delay=0.05), recovery=QUICK_RECOVERY)


@contextlib.contextmanager
def running(context: Context, component: BaseComponent) -> Iterator[Recorder]:
    """Init `component`, record its status topic from a probe node, spin both; destroy both after."""
    component.init_node(context=context)
    probe = Node("probe", context=context)
    status = Recorder(probe, ComponentStatus, f"/{component.component_name}/status")
    try:
        with Spinning(context, component, probe):
            yield status
    finally:
        component.destroy_node()
        probe.destroy_node()


def levels(recorder: Recorder) -> list[int]:
    return [m.status for m in recorder.snapshot()]


class Caller:
    """Calls <component>/execute_method from `node` and waits for the answer (sent once: calls change things)."""

    def __init__(self, node: Node, component: str) -> None:
        self._services = ServiceCaller(node)
        self._name = f"/{component}/execute_method"

    def __call__(self, name: str, kwargs_json: str = "") -> Any:
        return self._services.call(ExecuteMethod, self._name, ExecuteMethod.Request(name=name, kwargs_json=kwargs_json),
                                   10.0)


def heartbeats_pass(status: Recorder, n: int) -> None:
    """Let `n` heartbeats go by: time observed passing on the component itself, not slept."""
    seen = len(status.snapshot())
    wait_for(lambda: len(status.snapshot()) >= seen + n, 10.0, what=f"{n} more heartbeats")
