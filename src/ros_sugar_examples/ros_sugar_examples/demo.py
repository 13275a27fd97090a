"""`make demo`: the flagship recipe, end to end; exits 0 when the robot behaved as written.

    battery = Topic(name="/battery_level", msg_type=Float32)
    low_battery = Event(battery.msg.data < 10.0, on_change=True, name="low_battery")
    lidar.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(lidar.reset_algorithm), Action(lidar.restart)], max_retries=3))
    events_actions = {low_battery: [actions.log(msg="battery low: stopping the navigator"),
                                    actions.stop(component=navigator)]}

The Monitor executable runs in its own process (until its issue lands it only joins the
graph). Until the Launcher and the Monitor's event dispatch land, this script does their
part itself, in a few lines: it brings the components up and evaluates the events on each
battery message (topic index, trigger state, actions on a worker thread).
"""

from __future__ import annotations

import signal
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.node import Node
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
from ros_sugar.testing import ChildProcesses, Recorder, Spinning, wait_for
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
            node.create_subscription(topic.msg_type, name, lambda msg, name=name: self.on_message(name, msg),
                                     topic.qos_profile.to_profile())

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
    children = ChildProcesses()
    context = Context()
    rclpy.init(context=context)
    components, events_actions = recipe()
    lidar, navigator = components
    for component in components:
        component.init_node(context=context)
    node = Node("demo", context=context)
    loop = _EventLoop(node, events_actions)
    lidar_status = Recorder(node, ComponentStatus, "/lidar_driver/status")
    battery_pub = node.create_publisher(RosFloat32, "/battery_level", 10)
    spin = Spinning(context, node, *components)
    try:
        monitor = children.run_ros("ros_sugar_monitor", "monitor")
        wait_for(lambda: "monitor" in node.get_node_names(), 30.0, what="the monitor in the ROS graph")
        print("demo: monitor process is up")
        for component in components:
            assert component.start(), f"{component.component_name} did not start"
        print("demo: lidar_driver and navigator are active")

        def transitions() -> list[str]:
            seen = [LEVELS[m.status] for m in lidar_status.snapshot()]
            return [s for i, s in enumerate(seen) if i == 0 or s != seen[i - 1]]

        wait_for(lambda: transitions()[-2:] == ["ALGORITHM FAILURE", "HEALTHY"], 30.0,
                 what="the lidar driver to fail and recover on /lidar_driver/status")
        print(f"demo: lidar_driver status: {' -> '.join(transitions())} "
              f"(after {lidar.resets} resets and a restart)")

        wait_for(lambda: battery_pub.get_subscription_count() > 0, 10.0, what="the event loop to subscribe")
        for level in (30.0, 20.0, 12.0, 9.5, 8.0, 5.0):
            battery_pub.publish(RosFloat32(data=level))
            time.sleep(0.05)  # a battery draining, not a wait for a result
        wait_for(lambda: navigator.lifecycle_state == "inactive", 10.0, what="the navigator to stop")
        print(f"demo: navigator is {navigator.lifecycle_state}; events fired: {loop.fired}")
        ok = loop.fired == ["low_battery"] and lidar.resets == 3
        code = children.stop(monitor, signal.SIGINT)
        print(f"demo: monitor exited with {code}")
        print("demo: the robot behaved as the recipe says" if ok else "demo: UNEXPECTED behaviour")
        return code if ok else 1
    finally:
        children.reap()
        spin.close()
        loop.workers.shutdown(wait=True)
        for n in (node, *components):
            n.destroy_node()
        rclpy.try_shutdown(context=context)


if __name__ == "__main__":
    sys.exit(main())
