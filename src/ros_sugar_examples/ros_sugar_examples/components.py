"""Example components of the flagship recipe: a lidar driver whose filter fails, a draining battery, a navigator.

Each is a `BaseComponent` subclass of an importable module, so that the Launcher can run it in a
process of its own (``component_class: ros_sugar_examples.components:<Class>``). Their knobs are
class attributes, not constructor arguments: a component process is built from the recipe's
config, inputs and outputs only (docs/parameters.md).
"""

from __future__ import annotations

from typing import Any

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.utils import component_action

GO_TOPIC = "/demo/go"
"""The scenario starts when a message arrives here (an input of the simulated parts): the demo sends
it once everything watching the run has found everything it watches, however slow DDS discovery is."""


def _started(component: BaseComponent) -> bool:
    return GO_TOPIC in component.topics


class LidarDriver(BaseComponent):
    """Its scan filter fails `FAULT_AFTER` steps after the go; a reset does not clear the fault, a restart does."""

    FAULT_AFTER = 10  # steps (0.5 s at 20 Hz)

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.steps_since_start = 0
        self.resets = 0
        self.faulty = True

    def _execution_step(self) -> None:
        if not _started(self):
            return
        self.steps_since_start += 1
        if self.faulty and self.steps_since_start == self.FAULT_AFTER:
            self.health_status.set_fail_algorithm(algorithm_names=["scan_filter"])

    @component_action
    def reset_algorithm(self) -> bool:
        """Reset the scan filter (this fault needs more than a reset: returns False)."""
        self.resets += 1
        self.get_logger().info(f"lidar driver: reset #{self.resets} of the scan filter did not help")
        return False

    @component_action
    def restart(self) -> bool:
        """Restart the driver; the fault is cleared by the power cycle."""
        self.faulty = False
        self.steps_since_start = 0
        return super().restart()


class BatterySimulator(BaseComponent):
    """A battery draining while ACTIVE: publishes its level (std_msgs/Float32) on its first output.

    From `START` it loses `DRAIN` per step (at ``config.loop_rate``), from the go on, down to `FLOOR`.
    """

    START = 20.0
    DRAIN = 0.5
    FLOOR = 5.0

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.level = self.START

    def _execution_step(self) -> None:
        if not self.outputs:
            self.health_status.set_fail_component(component_names=[self.component_name])
            return
        topic = self.outputs[0]
        publisher = self.publishers_dict.get(topic.name)
        if publisher is None:
            return  # not configured (yet)
        publisher.publish(topic.msg_type(data=self.level))
        if _started(self):
            self.level = max(self.FLOOR, self.level - self.DRAIN)


class Navigator(BaseComponent):
    """Drives while ACTIVE; the recipe stops it when the battery is low."""

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.steps = 0

    def _execution_step(self) -> None:
        self.steps += 1
