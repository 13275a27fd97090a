"""`HealthStatus`: a component's health level and its sources; thread-safe, no ROS.

Levels are those of ``ros_sugar_msgs/ComponentStatus``. A change of level or of sources is
reported to the listeners (the component publishes at once); a new message text alone is
kept, and goes out with the next heartbeat, so that a failure repeated with varying text
does not flood the status topic. The source lists are cleared when healthy.
"""

from __future__ import annotations

import enum
import os
import threading
import time
from collections.abc import Callable, Sequence

import attrs

from .._shown import shown
from ..errors import InvalidType

INSTANCE_ENV = "SUGAR_INSTANCE_ID"  # set by the Launcher for each process it starts


def new_instance_id() -> str:
    """This process instance's id: the Launcher's (``SUGAR_INSTANCE_ID``), else ``<pid>-<start ns>``."""
    return os.environ.get(INSTANCE_ENV) or f"{os.getpid()}-{time.time_ns()}"


class StatusLevel(enum.IntEnum):
    HEALTHY = 0
    FAILURE_ALGORITHM_LEVEL = 1
    FAILURE_COMPONENT_LEVEL = 2
    FAILURE_SYSTEM_LEVEL = 3
    GENERAL_FAILURE = 4


@attrs.frozen
class StatusSnapshot:
    level: StatusLevel = StatusLevel.HEALTHY
    msg: str = ""
    topics: tuple[str, ...] = ()
    components: tuple[str, ...] = ()
    algorithms: tuple[str, ...] = ()


def _names(what: str, names: Sequence[str] | None) -> tuple[str, ...]:
    if names is None:
        return ()
    if isinstance(names, str):
        return (names,)
    if not all(isinstance(n, str) for n in names):
        raise InvalidType(f"{what} must be strings, got {shown(list(names))}")
    return tuple(names)


class HealthStatus:
    """The health of one component: set by the component, read by its fallbacks and the Monitor."""

    def __init__(self, component_name: str) -> None:
        self.component_name = component_name
        self._lock = threading.Lock()
        self._state = StatusSnapshot()
        self._listeners: list[Callable[[StatusSnapshot], None]] = []

    def subscribe(self, listener: Callable[[StatusSnapshot], None]) -> None:
        """Call `listener(snapshot)` on every change of level or sources (not of the message text alone)."""
        self._listeners.append(listener)

    @property
    def snapshot(self) -> StatusSnapshot:
        return self._state

    @property
    def level(self) -> StatusLevel:
        return self._state.level

    @property
    def is_healthy(self) -> bool:
        return self._state.level is StatusLevel.HEALTHY

    def _set(self, state: StatusSnapshot) -> None:
        with self._lock:
            changed = attrs.evolve(state, msg="") != attrs.evolve(self._state, msg="")
            self._state = state
        if changed:
            for listener in self._listeners:
                listener(state)

    def set_healthy(self) -> None:
        self._set(StatusSnapshot())

    def set_fail_algorithm(self, algorithm_names: Sequence[str] | None = None, msg: str = "") -> None:
        self._set(StatusSnapshot(StatusLevel.FAILURE_ALGORITHM_LEVEL, msg,
                                 algorithms=_names("algorithm_names", algorithm_names)))

    def set_fail_component(self, component_names: Sequence[str] | None = None, msg: str = "") -> None:
        """A component-level failure; the sources default to this component."""
        names = _names("component_names", component_names) or (self.component_name,)
        self._set(StatusSnapshot(StatusLevel.FAILURE_COMPONENT_LEVEL, msg, components=names))

    def set_fail_system(self, topic_names: Sequence[str] | None = None,
                        component_names: Sequence[str] | None = None, msg: str = "") -> None:
        self._set(StatusSnapshot(StatusLevel.FAILURE_SYSTEM_LEVEL, msg, topics=_names("topic_names", topic_names),
                                 components=_names("component_names", component_names)))

    def set_failure(self, msg: str = "") -> None:
        self._set(StatusSnapshot(StatusLevel.GENERAL_FAILURE, msg))
