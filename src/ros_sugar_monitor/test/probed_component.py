"""`Probed`: a test recipe's component that answers the probes the end-to-end tests call over execute_method:
its process (`pid`), how many times it was activated (`activated`), and a step that hangs on demand."""

from __future__ import annotations

import os
import threading
from typing import Any

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.utils import component_action

_FOREVER = threading.Event()  # never set


class Probed(BaseComponent):
    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.activations = 0
        self._hang_steps = threading.Event()

    def _execution_step(self) -> None:
        if self._hang_steps.is_set():
            self._hang_steps.clear()  # one step hangs; the ones after a restart, or of a new process, do not
            _FOREVER.wait()

    def on_activate(self, state: Any) -> Any:
        self.activations += 1
        return super().on_activate(state)

    @component_action
    def activated(self) -> bool:
        """How many times this instance was activated (a lifecycle restart adds one)."""
        return self.activations  # type: ignore[return-value]  # any JSON value is an answer

    @component_action
    def pid(self) -> bool:
        return os.getpid()  # type: ignore[return-value]

    @component_action
    def hang_next_step(self) -> bool:
        """The next `_execution_step` blocks for ever (a hung step)."""
        self._hang_steps.set()
        return True
