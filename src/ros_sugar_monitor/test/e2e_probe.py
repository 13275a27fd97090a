"""The outside observer of the end-to-end tests: a node on the test's Context that reads what a running recipe
does (the Monitor's EventTraces on /sugar/events, get_state, execute_method answers) and publishes its inputs.
Service names are relative: a probe node in a recipe's namespace reaches that recipe's components."""

from __future__ import annotations

import functools
import json
from typing import Any

from lifecycle_msgs.srv import GetState
from rclpy.node import Node

from ros_sugar.testing import Recorder, ServiceCaller, wait_for
from ros_sugar_msgs.msg import EventTrace
from ros_sugar_msgs.srv import ExecuteMethod

WAIT = 20.0  # seconds: discovery and process start-up on a loaded 2-core machine


def subscribed(pub: Any) -> bool:
    return bool(pub.get_subscription_count() > 0)


class GraphProbe:
    """Traces of /sugar/events, the publishers a test made (`publisher`), get_state and execute_method."""

    def __init__(self, node: Node, events_topic: str = "/sugar/events") -> None:
        self.node = node
        self.traces = Recorder(node, EventTrace, events_topic, depth=1000)
        self.publishers: list[Any] = []
        self.services = ServiceCaller(node)

    def publisher(self, msg_type: Any, name: str) -> Any:
        """A publisher of `name` that `wait_subscribed` waits on."""
        pub = self.node.create_publisher(msg_type, name, 100)
        self.publishers.append(pub)
        return pub

    def wait_subscribed(self) -> None:
        for pub in self.publishers:
            wait_for(functools.partial(subscribed, pub), WAIT, what=f"a subscriber of {pub.topic_name}")

    def fired(self, event: str, action: str | None = None) -> list[EventTrace]:
        return [t for t in self.traces.snapshot()
                if t.event_name == event and (action is None or t.action_name == action)]

    def wait_fired(self, event: str, count: int, action: str | None = None) -> list[EventTrace]:
        wait_for(lambda: len(self.fired(event, action)) >= count, WAIT,
                 what=f"{count} trace(s) of event '{event}'" + (f" action '{action}'" if action else ""))
        return self.fired(event, action)

    def state(self, name: str, timeout: float = WAIT) -> str:
        answer = self.services.call(GetState, f"{name}/get_state", GetState.Request(), timeout, retry=True)
        return str(answer.current_state.label)

    def execute(self, component: str, method: str, kwargs: dict[str, Any] | None = None,
                timeout: float = WAIT) -> Any:
        """The raw ExecuteMethod response of `component`'s `method`, sent once (it may change something)."""
        request = ExecuteMethod.Request(name=method, kwargs_json=json.dumps(kwargs or {}))
        return self.services.call(ExecuteMethod, f"{component}/execute_method", request, timeout)

    def call(self, component: str, method: str, timeout: float = WAIT) -> Any:
        """A getter's answer (JSON-decoded), asked again until one comes (a getter may run twice)."""
        response = self.services.call(ExecuteMethod, f"{component}/execute_method",
                                      ExecuteMethod.Request(name=method), timeout, retry=True)
        assert response.success, response.error_msg
        return json.loads(response.response_json)
