"""The reverse heartbeat: a component that has not heard the Monitor for a while goes to a safe state.

Off by default. A component whose config sets ``monitor_timeout`` (seconds) listens to the Monitor's
heartbeat (``monitor/status``, relative: the recipe's namespace); silent that long (the Monitor died,
or the network to its host is cut), the component runs its ``safe_state`` method (a
``@component_action`` of its own, the recipe's choice: stop the motors, hold the arm), once; when
the Monitor is heard again it runs ``safe_state_exit`` (if set), once. The clock starts when the
component's node is made, so a Monitor never heard counts as silent too. The methods run on the
component's call workers, with its ``action_timeout``, never on the executor.

`MonitorSilence` is the pure part (time passed in); `watch_monitor` wires it to a component.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import time
from typing import Any

from rclpy.qos import QoSProfile, ReliabilityPolicy

__all__ = ["MONITOR_STATUS_TOPIC", "MonitorSilence", "watch_monitor"]

MONITOR_STATUS_TOPIC = "monitor/status"  # relative: the Monitor node is named "monitor" in the recipe's namespace


class MonitorSilence:
    """``MonitorSilence(timeout, now)``: `heard` each heartbeat, `check` says "lost" or "back" once each."""

    def __init__(self, timeout: float, now: float) -> None:
        self.timeout = timeout
        self.last_heard = now  # from the start: a Monitor never heard is silent too
        self.safe = False
        self.entered = 0

    def heard(self, now: float) -> str | None:
        self.last_heard = now
        if self.safe:
            self.safe = False
            return "back"
        return None

    def check(self, now: float) -> str | None:
        if not self.safe and now - self.last_heard >= self.timeout:
            self.safe = True
            self.entered += 1
            return "lost"
        return None


def watch_monitor(component: Any) -> MonitorSilence | None:
    """For a component whose config sets ``monitor_timeout``: subscribe to the Monitor's heartbeat, check
    its silence (a timer at a fifth of the timeout), run the safe-state methods; None when off."""
    config = component.config
    timeout = getattr(config, "monitor_timeout", None)
    if timeout is None:
        return None
    from ros_sugar_msgs.msg import ComponentStatus

    from ..errors import InvalidConfig
    from ..utils.component_action import find_component_action

    for field in ("safe_state", "safe_state_exit"):
        name = getattr(config, field)
        if name is not None and find_component_action(type(component), name) is None:
            raise InvalidConfig(f"component '{component.component_name}': config.{field} {name!r} is not a "
                                "@component_action of its class")
    silence = MonitorSilence(float(timeout), time.monotonic())
    logger = component.get_logger()

    def run(method: str | None, why: str) -> None:
        logger.warning(f"component '{component.component_name}': {why}"
                       + (f": running {method}" if method else ""))
        if method is not None:
            component._call_runner.submit(getattr(component, method), label=method, timeout=config.action_timeout)

    def on_status(_msg: Any) -> None:
        if silence.heard(time.monotonic()) == "back":
            run(config.safe_state_exit, "the Monitor is heard again: leaving the safe state")

    def tick() -> None:
        if silence.check(time.monotonic()) == "lost":
            run(config.safe_state, f"the Monitor not heard for {timeout:g} s (monitor_timeout): safe state")

    component.create_subscription(ComponentStatus, MONITOR_STATUS_TOPIC, on_status,
                                  QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    component.create_timer(float(timeout) / 5, tick)
    return silence
