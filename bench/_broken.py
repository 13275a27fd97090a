"""A component whose fault no restart fixes, for bench/persistent_fault.py (imported by its process)."""

from __future__ import annotations

import threading
from typing import Any

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.utils import component_action


class BreaksOnCue(BaseComponent):
    """Healthy until `break_now`; from then on every step raises, in this process and any restart of it."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._broken = threading.Event()

    def _execution_step(self) -> None:
        if self._broken.is_set():
            raise RuntimeError("encoder cable cut")

    @component_action
    def break_now(self) -> bool:
        self._broken.set()
        return True
