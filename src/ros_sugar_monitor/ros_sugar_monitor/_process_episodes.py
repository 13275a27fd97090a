"""`ProcessEpisodes`: the Launcher's process-level recovery episodes, as ``sugar/recoveries`` records.

One episode per run of crashes of one process (source ``"launcher"``): it opens at the first
crash (an exit nobody asked for, a requested respawn, a frozen process killed), each respawn is an
attempt (``respawn``), which is ``verifying`` once the new process is up, ``failed`` when it crashes
too, and ``verified`` when it has run the policy's ``stable_after``: the episode is then closed
``recovered``. A spent budget closes it ``gave_up``; a shutdown, ``cancelled``. Pure: times are
passed in; every method returns the record to publish (or None), the Launcher publishes it.
Thread-safe: the methods hold `lock` (the watch thread and the bring-up threads call them); a
caller reading a record (``to_msg``) holds it too.
"""

from __future__ import annotations

import functools
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

from ros_sugar.core.recovery_record import EpisodeRecord
from ros_sugar.core.status import StatusLevel

__all__ = ["ProcessEpisodes"]

SOURCE = "launcher"
LEVEL = int(StatusLevel.FAILURE_COMPONENT_LEVEL)  # the process itself failed
_F = TypeVar("_F", bound=Callable[..., Any])


def _locked(method: _F) -> _F:
    @functools.wraps(method)
    def run(self: ProcessEpisodes, *args: Any, **kwargs: Any) -> Any:
        with self.lock:
            return method(self, *args, **kwargs)

    return run  # type: ignore[return-value]


class ProcessEpisodes:
    """The open episode of each process name, and how many each name had."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self._open: dict[str, EpisodeRecord] = {}
        self._count: dict[str, int] = {}

    @_locked
    def open(self, name: str) -> EpisodeRecord | None:
        return self._open.get(name)

    @_locked
    def crashed(self, name: str, why: str, now: float, instance_id: str = "",
                wall: float | None = None) -> EpisodeRecord:
        """Process `name` (instance `instance_id`) crashed (`why`): a new episode, or a failed attempt of
        the open one."""
        record = self._open.get(name)
        if record is None:
            self._count[name] = self._count.get(name, 0) + 1
            record = EpisodeRecord(component=name, source=SOURCE, episode=self._count[name], level=LEVEL, trigger=why,
                                   started=now, started_wall=time.time() if wall is None else wall,
                                   instance_id=instance_id)
            self._open[name] = record
        else:
            record.end("failed", now, why)
            record.move("recovering", why)
        return record

    @_locked
    def respawning(self, name: str, now: float, instance_id: str) -> EpisodeRecord | None:
        """A new process of `name` (`instance_id`) was started: the episode's next attempt."""
        record = self._open.get(name)
        if record is None:
            return None
        record.begin("respawn", now)
        record.instance_id = instance_id
        record.move("recovering")
        return record

    @_locked
    def up(self, name: str, now: float) -> EpisodeRecord | None:
        """The respawned process is up (ACTIVE, or ready): its attempt is verified by a run that lasts."""
        record = self._open.get(name)
        if record is None or record.last is None or record.last.outcome != "running":
            return None
        record.end("verifying", now)
        record.move("verifying")
        return record

    @_locked
    def recovered(self, name: str, now: float, detail: str) -> EpisodeRecord | None:
        """The respawned process ran long enough: the episode is closed, recovered."""
        record = self._open.pop(name, None)
        if record is None:
            return None
        record.end("verified", now, detail)
        record.move("recovered", detail)
        return record

    @_locked
    def gave_up(self, name: str, now: float, detail: str) -> EpisodeRecord | None:
        """The budget is spent: the episode is closed, given up."""
        record = self._open.pop(name, None)
        if record is None:
            return None
        record.move("gave_up", detail)
        return record

    @_locked
    def cancelled(self, now: float) -> list[EpisodeRecord]:
        """The Launcher stops: every open episode is closed, cancelled."""
        records, self._open = list(self._open.values()), {}
        for record in records:
            record.end("cancelled", now)
            record.move("cancelled", "the launcher stopped")
        return records
