"""The simulated robot of the flagship recipe: a draining battery, odometry, a navigator, a flaky lidar driver
and a camera driver whose link fails for good.

Each is a `BaseComponent` subclass of an importable module, so that the Launcher can run it in a
process of its own (``component_class: ros_sugar_examples.components:<Class>``). Their knobs are
class attributes, not constructor arguments: a component process is built from the recipe's
config, inputs and outputs only (docs/parameters.md). Topics are the recipe's: each class says
which of its ``inputs``/``outputs`` it reads and writes, by position.

The scenario starts when a message arrives on the go topic (the mission's goal; an input of the lidar
and camera drivers too): the demo sends it once everything watching the run has found everything it
watches, however slow DDS discovery is. The drivers' faults are scripted in seconds since that
message; a driver process started after it (a respawn) never heard it, and runs clean.
"""

from __future__ import annotations

import math
import os
import threading
import time
from typing import Any

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry as OdometryMsg
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.utils import component_action

CRASH_EXIT_CODE = 3  # what the lidar driver's process exits with when it "crashes"


def _since_go(component: BaseComponent) -> float | None:
    """Seconds since the go message reached `component` (its first input), None before it (or without it)."""
    if not component.inputs:
        return None
    received = component.topics.received.get(component.inputs[0].name)
    return None if received is None else time.monotonic() - received


def _command(component: BaseComponent) -> Any:
    """The latest message on the component's first input, or None: none yet, or older than that topic's
    ``data_timeout`` (a stale command is no command: a robot whose navigator went quiet stops)."""
    if not component.inputs:
        return None
    topic = component.inputs[0]
    cmd = component.topics.get(topic.name)
    if cmd is None or topic.data_timeout is None:
        return cmd
    fresh = component.topics.clock() - component.topics.received[topic.name] <= topic.data_timeout
    return cmd if fresh else None


class BatterySimulator(BaseComponent):
    """A battery that drains while the robot drives: publishes its level (std_msgs/Float32) on its first
    output at every step (``config.loop_rate``); from `START` it loses `DRAIN` per step while the latest
    fresh velocity command on its first input (geometry_msgs/Twist) is not zero, down to `FLOOR`. (So the level
    says how far the robot went, whenever it started.)"""

    START = 20.0
    DRAIN = 0.25
    FLOOR = 5.0

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.level = self.START

    def _execution_step(self) -> None:
        publisher = self.publishers_dict.get(self.outputs[0].name) if self.outputs else None
        if publisher is None:
            self.health_status.set_fail_component(msg="battery: no output topic to publish the level on")
            return
        publisher.publish(self.outputs[0].msg_type(data=self.level))
        cmd = _command(self)
        if cmd is not None and (cmd.linear.x or cmd.linear.y):
            self.level = max(self.FLOOR, self.level - self.DRAIN)


class Odometry(BaseComponent):
    """Integrates the fresh velocity commands of its first input (geometry_msgs/Twist; a stale one is no
    command) into a pose, published as nav_msgs/Odometry on its first output at every step once it has heard
    a first command (so that odometry on the graph means the base is commanded). The robot starts at (0, 0)."""

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.x = self.y = 0.0
        self._last: float | None = None

    def _execution_step(self) -> None:
        now = time.monotonic()
        dt, self._last = (0.0 if self._last is None else now - self._last), now
        cmd = _command(self)
        if cmd is not None:
            self.x += cmd.linear.x * dt
            self.y += cmd.linear.y * dt
        publisher = self.publishers_dict.get(self.outputs[0].name) if self.outputs else None
        heard = bool(self.inputs) and self.topics.get(self.inputs[0].name) is not None
        if publisher is not None and heard:
            msg = OdometryMsg()
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.pose.pose.position.x, msg.pose.pose.position.y = self.x, self.y
            msg.twist.twist = cmd if cmd is not None else Twist()
            publisher.publish(msg)


class Navigator(BaseComponent):
    """Drives (holonomic, straight line) to its goal at its speed: velocity commands (geometry_msgs/Twist)
    on its first output at every step, from the pose (nav_msgs/Odometry) on its first input (the start
    pose (0, 0) until the first odometry arrives).

    Its `stop` is the robot's stop (zero velocity), as in Sugarcoat's example: not the lifecycle
    stop, which stays the built-in ``actions.stop(component=...)``."""

    CRUISE = 1.0  # m/s
    SLOW = 0.3  # m/s
    ARRIVED = 0.05  # m

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.goal: tuple[float, float] | None = None
        self.speed = 0.0

    def _execution_step(self) -> None:
        twist = Twist()
        odom = self.topics.get(self.inputs[0].name) if self.inputs else None
        x, y = (odom.pose.pose.position.x, odom.pose.pose.position.y) if odom is not None else (0.0, 0.0)
        if self.goal is not None:
            dx, dy = self.goal[0] - x, self.goal[1] - y
            distance = math.hypot(dx, dy)
            if distance < self.ARRIVED:
                self.goal = None
                self.get_logger().info("navigator: arrived")
            else:
                v = min(self.speed, distance * self.config.loop_rate)
                twist.linear.x, twist.linear.y = v * dx / distance, v * dy / distance
        self._publish(twist)

    def _publish(self, twist: Twist) -> None:
        publisher = self.publishers_dict.get(self.outputs[0].name) if self.outputs else None
        if publisher is not None:
            publisher.publish(twist)

    @component_action(description={
        "type": "function",
        "function": {
            "name": "navigate_to",
            "description": "Drive the robot to the point (x, y) of the map frame, in metres, at cruise speed.",
            "parameters": {"type": "object",
                           "properties": {"x": {"type": "number", "description": "metres"},
                                          "y": {"type": "number", "description": "metres"}},
                           "required": ["x", "y"]},
        },
    })
    def navigate_to(self, *, x: float, y: float) -> bool:
        self.goal, self.speed = (float(x), float(y)), self.CRUISE
        self.get_logger().info(f"navigator: navigating to ({x:g}, {y:g}) at {self.speed:g} m/s")
        return True

    @component_action
    def slow_down(self) -> bool:
        """Drive on at the slow speed (0.3 m/s)."""
        self.speed = min(self.speed, self.SLOW)
        self.get_logger().info(f"navigator: slowing down to {self.speed:g} m/s")
        return True

    @component_action
    def stop(self) -> bool:
        """Stop the robot now (zero velocity) and drop the goal; the component stays ACTIVE."""
        self.goal, self.speed = None, 0.0
        self._publish(Twist())
        self.get_logger().info("navigator: robot stopped")
        return True


class DeviceLost(RuntimeError):
    """The lidar driver lost its device (its crash, in a process shared with other components)."""


class LidarDriver(BaseComponent):
    """A flaky lidar driver. Input: the go topic. Its faults, in seconds since the go:

    - `ALGORITHM_FAULT_AT`: its scan filter diverges (an algorithm-level failure); the first reset of
      the filter does not help, the second does (the recipe's fallbacks retry it, backing off);
    - `HANG_AT`: a step blocks on a device read that never returns; deactivating the driver closes
      the device, which ends the read (so a lifecycle restart recovers it);
    - `CRASH_AT`: the device is lost: with ``crash_exits_process`` (the default, one process per
      component) the driver's process exits with `CRASH_EXIT_CODE`; without it (threaded mode, where
      an exit would end the whole robot), every step raises `DeviceLost` until the driver is
      reactivated.
    """

    ALGORITHM_FAULT_AT = 0.5
    HANG_AT = 2.5
    CRASH_AT = 6.5
    READ_TIMEOUT = 60.0  # the blocked read's own limit, far beyond any step_timeout

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.crash_exits_process = True
        self.resets = 0
        self.crashed = False
        self._done: set[str] = set()  # the faults already injected (each happens once)
        self._device_closed = threading.Event()

    def _execution_step(self) -> None:
        if self.crashed:
            raise DeviceLost("lidar driver: device lost")
        since = _since_go(self)
        if since is None:
            return
        if since >= self.ALGORITHM_FAULT_AT and self._once("algorithm"):
            self.health_status.set_fail_algorithm(algorithm_names=["scan_filter"])
        elif since >= self.HANG_AT and self._once("hang"):
            self.get_logger().warning("lidar driver: a read from the device blocks")
            self._device_closed.wait(self.READ_TIMEOUT)
            self.get_logger().info("lidar driver: the blocked read ended (device closed)")
        elif since >= self.CRASH_AT and self._once("crash"):
            if self.crash_exits_process:
                self.get_logger().error(f"lidar driver: device lost: exiting with {CRASH_EXIT_CODE}")
                os._exit(CRASH_EXIT_CODE)
            self.get_logger().error("lidar driver: device lost (steps raise until it is reactivated)")
            self.crashed = True

    def _once(self, fault: str) -> bool:
        if fault in self._done:
            return False
        self._done.add(fault)
        return True

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._device_closed.clear()  # the device is open again
        if self.crashed:
            self.crashed = False
            self.health_status.set_healthy()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._device_closed.set()  # closing the device ends a blocked read
        return super().on_deactivate(state)

    @component_action
    def reset_algorithm(self) -> bool:
        """Reset the scan filter; True once it converged again (the first reset of a fault does not help)."""
        self.resets += 1
        ok = self.resets % 2 == 0
        self.get_logger().info(f"lidar driver: reset #{self.resets} of the scan filter "
                               + ("cleared the fault" if ok else "did not help"))
        return ok


class CameraLinkLost(RuntimeError):
    """The camera driver's link to its sensor is gone, for good: what every step raises once it failed."""


class CameraDriver(BaseComponent):
    """A camera driver whose sensor link fails for good. Input: the go topic.

    From `LINK_LOST_AT` seconds after the go, every step raises `CameraLinkLost`: a fault that a
    restart does not fix (the link stays down through every lifecycle transition), so that each
    restart of the recipe's fallbacks is followed by the same failure inside its verification
    window. Before it, a step publishes nothing (the frames are not simulated).
    """

    LINK_LOST_AT = 4.5

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.link_lost = False  # latched: no transition brings the link back

    def _execution_step(self) -> None:
        if not self.link_lost:
            since = _since_go(self)
            if since is None or since < self.LINK_LOST_AT:
                return
            self.link_lost = True
            self.get_logger().error("camera driver: the sensor link is lost (a restart does not bring it back)")
        raise CameraLinkLost("camera driver: no frame: the sensor link is down")
