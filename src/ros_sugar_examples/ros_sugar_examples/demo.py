"""`make demo`: the flagship recipe, end to end; exits 0 when the robot behaved as written.

    battery = Topic(name="/battery_level", msg_type=Float32)
    low_battery = Event(battery.msg.data < 10.0, on_change=True, name="low_battery")
    lidar.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(lidar.reset_algorithm), Action(lidar.restart)], max_retries=3))
    events_actions = {low_battery: [actions.log(msg="battery low: stopping the navigator"),
                                    actions.stop(component=navigator)]}

The Monitor executable runs in its own process, supervised by `ros_sugar_monitor.processes`
(its log lines are echoed as ``[monitor] ...``; until its issue lands it only joins the graph).
Until the Launcher and the Monitor's event dispatch land, this script does their part itself,
in a few lines: it brings the components up, each node on a single-threaded executor of its
own, and evaluates the events on each battery message (topic index, trigger state, actions on
a worker thread).
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from types import FrameType
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar import actions
from ros_sugar.core import (
    Action,
    ActionContext,
    Backoff,
    BaseComponentConfig,
    ComponentFallbacks,
    Event,
    EventIndex,
    Fallback,
    TopicCache,
)
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32
from ros_sugar_monitor.processes import ProcessSupervisor
from ros_sugar_msgs.msg import ComponentStatus

from .components import LidarDriver, Navigator

LEVELS = {0: "HEALTHY", 1: "ALGORITHM FAILURE", 2: "COMPONENT FAILURE", 3: "SYSTEM FAILURE", 4: "FAILURE"}


def recipe() -> tuple[list[Any], dict[Event, list[Action]]]:
    config = BaseComponentConfig(loop_rate=20, status_rate=4, fallback_backoff=Backoff(initial=0.2, max_delay=1.0))
    lidar = LidarDriver("lidar_driver", config=config)
    navigator = Navigator("navigator", config=config)
    lidar.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(lidar.reset_algorithm), Action(lidar.restart)], max_retries=3))
    battery = Topic(name="/battery_level", msg_type=Float32)
    low_battery = Event(battery.msg.data < 10.0, on_change=True, name="low_battery")
    events_actions = {low_battery: [actions.log(msg="battery low: stopping the navigator"),
                                    actions.stop(component=navigator)]}
    return [lidar, navigator], events_actions


def _wait(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    """Wait until `predicate()` holds; after `timeout` seconds fail, naming `what`."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"demo: timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.01)


def _spin(context: Context, node: Node) -> tuple[SingleThreadedExecutor, threading.Thread]:
    """Spin `node` on a single-threaded executor of its own, on a thread (as the Launcher will)."""
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def run() -> None:
        try:
            executor.spin()
        except ExternalShutdownException:
            pass

    thread = threading.Thread(target=run, name=f"spin-{node.get_name()}", daemon=True)
    thread.start()
    return executor, thread


class _StatusLog:
    """The status levels a component published, in order."""

    def __init__(self, node: Node, component: str) -> None:
        self._levels: list[str] = []
        self._lock = threading.Lock()
        node.create_subscription(ComponentStatus, f"/{component}/status", self._store, 100)

    def _store(self, msg: Any) -> None:
        with self._lock:
            self._levels.append(LEVELS[msg.status])

    def transitions(self) -> list[str]:
        """The levels with repeats collapsed: HEALTHY -> ALGORITHM FAILURE -> HEALTHY."""
        with self._lock:
            seen = list(self._levels)
        return [s for i, s in enumerate(seen) if i == 0 or s != seen[i - 1]]


def _exit_on_sigterm(signum: int, _frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)  # unwinds through main's cleanup, like Ctrl-C does


class _EventLoop:
    """The part of the Monitor this demo stands in for: evaluate the events reading each message."""

    def __init__(self, node: Node, events_actions: dict[Event, list[Action]]) -> None:
        self.index = EventIndex(events_actions)
        self.actions = events_actions
        self.triggers = {e.id: e.trigger() for e in self.index.events}
        self.cache = TopicCache()
        self.context = ActionContext(node=node, topics=self.cache)
        self.workers = ThreadPoolExecutor(max_workers=2)
        self.fired: list[str] = []
        for name, topic in self.index.topics.items():
            node.create_subscription(topic.msg_type, name, self._handler(name), topic.qos_profile.to_profile())

    def _handler(self, name: str) -> Callable[[Any], None]:
        return lambda msg: self.on_message(name, msg)

    def on_message(self, name: str, msg: Any) -> None:
        self.cache.put(name, msg)
        now = time.monotonic()
        for event in self.index.events_for(name):
            if self.triggers[event.id].update(now, event.condition.truth(self.cache, now)):
                self.fired.append(event.name)
                print(f"demo: event '{event.name}' fired: {event.condition.values_read(self.cache)}")
                for action in self.actions[event]:
                    self.workers.submit(self.run, event, action)

    def run(self, event: Event, action: Action) -> None:
        try:
            action.execute(self.context)
        except Exception as exc:  # the outermost boundary: log with the event's name, go on
            print(f"demo: event '{event.name}': action '{action.label}' failed: {type(exc).__name__}: {exc}")


def main() -> int:
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    components, events_actions = recipe()
    lidar, navigator = components
    for component in components:
        component.init_node(context=context)
    node = Node("demo", context=context)
    loop = _EventLoop(node, events_actions)
    lidar_status = _StatusLog(node, "lidar_driver")
    battery_pub = node.create_publisher(RosFloat32, "/battery_level", 10)
    spinners = [_spin(context, n) for n in (node, *components)]
    try:
        with ProcessSupervisor() as processes:
            monitor = processes.run_ros("ros_sugar_monitor", "monitor", echo=True)
            _wait(lambda: "monitor" in node.get_node_names() or monitor.poll() is not None, 30.0,
                  "the monitor in the ROS graph")
            if monitor.poll() is not None:
                print(f"demo: the monitor exited with {monitor.poll()} at start:\n{monitor.output()}")
                return 1
            print(f"demo: monitor process is up (pid {monitor.pid})")
            for component in components:
                assert component.start(), f"{component.component_name} did not start"
            print("demo: lidar_driver and navigator are active")

            _wait(lambda: lidar_status.transitions()[-2:] == ["ALGORITHM FAILURE", "HEALTHY"], 30.0,
                  "the lidar driver to fail and recover on /lidar_driver/status")
            print(f"demo: lidar_driver status: {' -> '.join(lidar_status.transitions())} "
                  f"(after {lidar.resets} resets and a restart)")

            _wait(lambda: battery_pub.get_subscription_count() > 0, 10.0, "the event loop to subscribe")
            for level in (30.0, 20.0, 12.0, 9.5, 8.0, 5.0):
                battery_pub.publish(RosFloat32(data=level))
                time.sleep(0.05)  # a battery draining, not a wait for a result
            _wait(lambda: navigator.lifecycle_state == "inactive", 10.0, "the navigator to stop")
            print(f"demo: navigator is {navigator.lifecycle_state}; events fired: {loop.fired}")
            ok = loop.fired == ["low_battery"] and lidar.resets == 3
            code = monitor.stop(signal.SIGINT)
            print(f"demo: monitor exited with {code}")
        print("demo: the robot behaved as the recipe says" if ok else "demo: UNEXPECTED behaviour")
        return code if ok else 1
    finally:
        for executor, _thread in spinners:
            executor.shutdown(timeout_sec=5.0)
        for _executor, thread in spinners:
            thread.join(timeout=5.0)
        loop.workers.shutdown(wait=True)
        for n in (node, *components):
            n.destroy_node()
        try_shutdown(context=context)

if __name__ == "__main__":
    sys.exit(main())
