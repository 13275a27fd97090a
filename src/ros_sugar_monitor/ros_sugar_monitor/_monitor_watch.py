"""`MonitorWatch`: is the Monitor process alive, judged by its heartbeat (who watches the watcher).

The Monitor publishes a ``ComponentStatus`` on ``<monitor node>/status`` at 5 Hz with its own
instance id (the contract). The Launcher expects the instance it started (`expect`), counts only
that instance's heartbeats (`heard`; an empty id counts too), and judges it silent once no
heartbeat came for `timeout` seconds since the last one (`silent`). Until the instance's first
heartbeat it is not judged: a Monitor that publishes none (an older one) is not killed for it,
and `unheard_since` lets the Launcher say so once. Pure: time is passed in; thread-safe (the
subscription's thread feeds it, the Launcher's watch thread reads it).
"""

from __future__ import annotations

import threading

__all__ = ["MonitorWatch"]


class MonitorWatch:
    def __init__(self, timeout: float) -> None:
        self.timeout = timeout
        self._lock = threading.Lock()
        self.instance = ""
        self._expected_at: float | None = None
        self._last: float | None = None
        self.ignored = 0  # heartbeats of another instance (a stale Monitor)

    def expect(self, instance_id: str, now: float) -> None:
        """A new Monitor process `instance_id` was started at `now`: not judged until it is heard."""
        with self._lock:
            self.instance, self._expected_at, self._last = instance_id, now, None

    def forget(self) -> None:
        """No Monitor process runs (it exited, or the Launcher stops): nothing to judge."""
        with self._lock:
            self._expected_at = self._last = None

    def heard(self, instance_id: str, now: float) -> bool:
        """A heartbeat of `instance_id` at `now`; True when it is the expected instance's first one."""
        with self._lock:
            if self._expected_at is None:
                return False
            if instance_id and instance_id != self.instance:
                self.ignored += 1
                return False
            first = self._last is None
            self._last = now
            return first

    def deadline(self) -> float | None:
        """When the expected instance will be silent for `timeout`, if it has been heard."""
        with self._lock:
            return None if self._last is None else self._last + self.timeout

    def silent(self, now: float) -> float | None:
        """Seconds since the last heartbeat when that is `timeout` or more, else None."""
        with self._lock:
            if self._last is None or now - self._last < self.timeout:
                return None
            return now - self._last

    def unheard_since(self) -> float | None:
        """When the expected instance was started, while none of its heartbeats has come."""
        with self._lock:
            return self._expected_at if self._last is None else None
