"""Example components of the flagship recipe: a lidar driver whose filter fails, and a navigator."""

from __future__ import annotations

from typing import Any

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.utils import component_action


class LidarDriver(BaseComponent):
    """Its filter fails on the first step after every (re)start; only a restart clears the fault."""

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.steps_since_start = 0
        self.resets = 0
        self.faulty = True

    def _execution_step(self) -> None:
        self.steps_since_start += 1
        if self.faulty and self.steps_since_start == 1:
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


class Navigator(BaseComponent):
    """Drives while ACTIVE; the recipe stops it when the battery is low."""

    def __init__(self, component_name: str, **kwargs: Any) -> None:
        super().__init__(component_name, **kwargs)
        self.steps = 0

    def _execution_step(self) -> None:
        self.steps += 1
