"""A component class and Monitor functions for the Monitor's process tests (on PYTHONPATH there):
``-p component_class:=monitor_recipe:ValueRecorder`` and ``monitor_recipe:boom`` / ``monitor_recipe:hang``."""

from __future__ import annotations

import os
import threading
from typing import Any

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.utils import component_action

_FOREVER = threading.Event()  # never set


class ValueRecorder(BaseComponent):
    """Keeps every value `record` was called with; `recorded` and `pid` answer through execute_method."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.values: list[float] = []

    @component_action
    def record(self, value: float) -> bool:
        self.values.append(value)
        return True

    @component_action
    def recorded(self) -> bool:
        return self.values  # type: ignore[return-value]  # any JSON value is an answer

    @component_action
    def pid(self) -> bool:
        return os.getpid()  # type: ignore[return-value]


def boom() -> bool:
    raise RuntimeError("boom")


def hang() -> bool:
    _FOREVER.wait()
    return True
