"""What the bench's recipes run in their processes (bench/ is on their PYTHONPATH: `_recipe:stamp`, ...).

- `stamp(value)`: a plain function, so it runs in the Monitor's process; it appends
  ``value monotonic-time`` to the file ``$SUGAR_BENCH_STAMPS`` (the time is taken first).
- `Sink`: a component that counts the messages of each of its inputs (``received``) and keeps
  the value and call time of each ``record(value)``; ``hang_next_step`` makes its next step block.
- `Crasher`: a component whose every process exits with 3 in its configure (a crash loop).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from typing import Any

from ros_sugar.core.base_component import BaseComponent
from ros_sugar.utils import component_action

STAMPS_ENV = "SUGAR_BENCH_STAMPS"
_FOREVER = threading.Event()  # never set
_stamps_fd: list[int] = []


def stamp(value: float) -> bool:
    """Record when the Monitor called this action, for the value that triggered it."""
    now = time.monotonic()
    if not _stamps_fd:
        _stamps_fd.append(os.open(os.environ[STAMPS_ENV], os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644))
    os.write(_stamps_fd[0], f"{value!r} {now!r}\n".encode())
    return True


def stamps(path: str) -> dict[float, float]:
    """What `stamp` wrote in `path`: {value: call time}."""
    try:
        with open(path, encoding="utf-8") as f:
            return {float(v): float(t) for v, t in (line.split() for line in f if line.endswith("\n"))}
    except FileNotFoundError:
        return {}


class Sink(BaseComponent):
    """Counts its inputs' messages; records `record` calls; can hang one step."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._counts: dict[str, int] = {}
        self._calls: list[tuple[float, float]] = []
        self._hang = threading.Event()

    def _cache_input(self, name: str) -> Callable[[Any], None]:
        store = super()._cache_input(name)
        counts = self._counts
        counts.setdefault(name, 0)

        def counted(msg: Any) -> None:
            counts[name] += 1
            store(msg)

        return counted

    def _execution_step(self) -> None:
        if self._hang.is_set():
            self._hang.clear()  # one step hangs; the ones of a new process do not
            _FOREVER.wait()
        self.health_status.set_healthy()

    @component_action
    def record(self, value: float) -> bool:
        """Keep the value and the time of this call."""
        self._calls.append((value, time.monotonic()))
        return True

    @component_action
    def recorded(self) -> bool:
        """Every (value, call time) kept so far, and forget them."""
        calls, self._calls = self._calls, []
        return calls  # type: ignore[return-value]  # any JSON value is an answer

    @component_action
    def received(self) -> bool:
        """Messages received on each input so far."""
        return dict(self._counts)  # type: ignore[return-value]

    @component_action
    def pid(self) -> bool:
        return os.getpid()  # type: ignore[return-value]

    @component_action
    def hang_next_step(self) -> bool:
        """The next step blocks for ever (a hung step)."""
        self._hang.set()
        return True


class Crasher(BaseComponent):
    """Every process of it exits with 3 in on_configure: the Launcher's bring-up sees a crash loop."""

    def on_configure(self, state: Any) -> Any:
        os._exit(3)
