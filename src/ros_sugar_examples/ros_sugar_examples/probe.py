"""The demo's observer: a node on a Context of its own that watches a running recipe from outside.

It reads what any ROS 2 tool could read: ``<component>/status`` (`ComponentStatus`), the Monitor's
``/sugar/events`` (`EventTrace`), a topic's data, ``/rosout`` (the components' log lines), and a
component's lifecycle state (``<name>/get_state``). Every change it sees goes on a `timeline`
(seconds since the probe started); `until(predicate, timeout, what)` waits on its messages (woken
by each one, no polling) and says what it was waiting for when the deadline passes.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from lifecycle_msgs.srv import GetState
from rcl_interfaces.msg import Log
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from std_msgs.msg import Empty

from ros_sugar_monitor.monitor import EVENTS_TOPIC
from ros_sugar_msgs.msg import ComponentStatus, EventTrace

__all__ = ["LEVELS", "Firing", "Probe"]

LEVELS = {0: "HEALTHY", 1: "ALGORITHM FAILURE", 2: "COMPONENT FAILURE", 3: "SYSTEM FAILURE", 4: "FAILURE"}
# what rcl publishes /rosout with (reliable, transient local, depth 1000): lines logged before we matched arrive too
_ROSOUT_QOS = QoSProfile(depth=1000, reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


class Firing:
    """One firing of an event, as its EventTraces tell it (one trace per action)."""

    def __init__(self, event: str, stamp: tuple[int, int], values: dict[str, Any]) -> None:
        self.event, self.stamp, self.values = event, stamp, values
        self.actions: list[tuple[str, bool, str, float]] = []  # (name, success, outcome, latency s)


class Probe:
    """``Probe("demo_probe")``: make it before the system starts, `close()` it after."""

    def __init__(self, name: str) -> None:
        self.t0 = time.monotonic()
        self.timeline: list[tuple[float, str]] = []
        self._changed = threading.Condition(threading.RLock())
        self.levels: dict[str, list[str]] = {}  # component -> its status levels, repeats collapsed
        self.firings: list[Firing] = []
        self.logs: list[tuple[str, str]] = []  # (logger name, line)
        self.data: dict[str, list[Any]] = {}  # topic -> values seen
        self._log_marks: dict[str, tuple[str, ...]] = {}  # logger -> the substrings that put a line on the timeline
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self.node.create_subscription(EventTrace, EVENTS_TOPIC, self._on_trace, 100)
        self.node.create_subscription(Log, "/rosout", self._on_log, _ROSOUT_QOS)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name=f"spin-{name}", daemon=True)
        self._thread.start()

    # --- what it watches --------------------------------------------------------------------------
    def watch_status(self, component: str) -> None:
        self.levels[component] = []
        self.node.create_subscription(ComponentStatus, f"/{component}/status",
                                      lambda msg: self._on_status(component, msg), 100)

    def watch_data(self, topic: str, msg_type: Any, field: str = "data") -> None:
        self.data[topic] = []
        self.node.create_subscription(msg_type, topic, lambda msg: self._on_data(topic, getattr(msg, field)), 100)

    def watch_log(self, logger: str, *marks: str) -> None:
        """Put `logger`'s ``/rosout`` lines that contain one of `marks` on the timeline (all are kept in `logs`)."""
        self._log_marks[logger] = marks

    def note(self, text: str) -> None:
        with self._changed:
            self.timeline.append((time.monotonic() - self.t0, text))
            self._changed.notify_all()

    def _on_status(self, component: str, msg: Any) -> None:
        level = LEVELS.get(int(msg.status), f"status {msg.status}")
        with self._changed:
            seen = self.levels[component]
            if seen and seen[-1] == level:
                return
            seen.append(level)
            detail = f" ({', '.join(msg.src_algorithms)})" if msg.src_algorithms else ""
            self.note(f"{component} status: {level}{detail}")

    def _on_trace(self, msg: Any) -> None:
        stamp = (int(msg.trigger_stamp.sec), int(msg.trigger_stamp.nanosec))
        with self._changed:
            firing = next((f for f in self.firings if (f.event, f.stamp) == (msg.event_name, stamp)), None)
            if firing is None:
                firing = Firing(str(msg.event_name), stamp, json.loads(msg.values_json or "{}"))
                self.firings.append(firing)
                values = ", ".join(f"{k} = {v}" for k, v in firing.values.items())
                self.note(f"event '{firing.event}' fired: {values}")
            firing.actions.append((str(msg.action_name), bool(msg.success), str(msg.outcome), float(msg.latency_s)))
            verdict = "done" if msg.success else f"FAILED ({msg.outcome})"
            self.note(f"  action {msg.action_name}: {verdict}, {msg.latency_s * 1e3:.0f} ms after the trigger")

    def _on_log(self, msg: Any) -> None:
        name, line = str(msg.name), str(msg.msg)
        with self._changed:
            self.logs.append((name, line))
            if any(mark in line for mark in self._log_marks.get(name, ())):
                self.note(f"{name}: {line}")
            self._changed.notify_all()

    def _on_data(self, topic: str, value: Any) -> None:
        with self._changed:
            self.data[topic].append(value)
            self._changed.notify_all()

    # --- waiting and asking ---------------------------------------------------------------------------
    def until(self, predicate: Callable[[], bool], timeout: float, what: str) -> str | None:
        """Wait until `predicate()` holds (checked at each message); None, or what did not happen in time."""
        with self._changed:
            if self._changed.wait_for(predicate, timeout):
                return None
        return f"{what}: not seen within {timeout:g} s"

    def go(self, topic: str, timeout: float, *, starters: int = 2) -> str | None:
        """Publish the scenario's start on `topic` once the run can be watched whole: every watched
        component's status arrives, the Monitor's traces have a publisher, every watched data topic has
        a second reader (the Monitor), and `starters` components read `topic`. None, or what was missing."""
        publisher = self.node.create_publisher(Empty, topic, 1)

        def ready() -> bool:
            return (all(self.levels.values()) and self.node.count_publishers(EVENTS_TOPIC) >= 1
                    and all(self.node.count_subscribers(t) >= 2 for t in self.data)
                    and publisher.get_subscription_count() >= starters)

        problem = self.until(ready, timeout, "everything watched, and the Monitor, found before the start")
        if problem is None:
            publisher.publish(Empty())
            self.note(f"the scenario starts (a message on {topic})")
        return problem

    def lifecycle_state(self, component: str, timeout: float = 5.0) -> str:
        """`component`'s lifecycle state label, asked over ``/<component>/get_state``."""
        client = self.node.create_client(GetState, f"/{component}/get_state")
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                return f"unknown (/{component}/get_state not available)"
            future = client.call_async(GetState.Request())
            done = threading.Event()
            future.add_done_callback(lambda _f: done.set())
            if not done.wait(timeout):
                client.remove_pending_request(future)
                return f"unknown (no answer from /{component}/get_state in {timeout:g} s)"
            result = future.result()
            return str(result.current_state.label) if result is not None else "unknown (no answer)"
        finally:
            self.node.destroy_client(client)

    # --- the end -------------------------------------------------------------------------------------
    def _spin(self) -> None:
        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass

    def close(self) -> None:
        self._executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()
        try_shutdown(context=self.context)
