"""What the Monitor says of a high rate of firings, once per interval instead of once per firing. Pure: time
passed in. `DropTally`: actions the Monitor could not queue (its action runner was full), counted per event
and told once per interval; `FiringLog`: a firing's log line, at most one per interval per event.

When firings come faster than actions run, the runner's queue is bounded, and what does not fit is
dropped: each drop is still traced on ``/sugar/events`` ("not run: ..."), but a line per drop at
1 kHz would be the next bottleneck, so the log says, at most once per `interval` per event, how many
of that event's actions were dropped since its last line and why. `/diagnostics` shows the totals.
"""

from __future__ import annotations

import attrs

__all__ = ["DropTally", "FiringLog"]


@attrs.define
class _Event:
    total: int = 0
    since_told: int = 0
    told_at: float | None = None
    reason: str = ""


class DropTally:
    """``DropTally(interval=1.0)``: `dropped(event, reason, now)` per drop gives the line to log, or None."""

    def __init__(self, interval: float = 1.0) -> None:
        self.interval = interval
        self._events: dict[str, _Event] = {}
        self.total = 0

    def dropped(self, event: str, reason: str, now: float) -> str | None:
        e = self._events.setdefault(event, _Event())
        e.total += 1
        e.since_told += 1
        e.reason = reason
        self.total += 1
        if e.told_at is not None and now - e.told_at < self.interval:
            return None
        line = (f"event '{event}': {e.since_told} action(s) dropped"
                + ("" if e.told_at is None else f" in the last {now - e.told_at:.1f} s")
                + f" ({e.total} in all): {reason}")
        e.since_told, e.told_at = 0, now
        return line

    def pending(self, now: float) -> list[str]:
        """The lines owed for drops not told yet, once their interval is over (call it from a timer)."""
        lines = []
        for name, e in self._events.items():
            if e.since_told and e.told_at is not None and now - e.told_at >= self.interval:
                lines.append(f"event '{name}': {e.since_told} action(s) dropped in the last "
                             f"{now - e.told_at:.1f} s ({e.total} in all): {e.reason}")
                e.since_told, e.told_at = 0, now
        return lines

    def of(self, event: str) -> int:
        e = self._events.get(event)
        return 0 if e is None else e.total


class FiringLog:
    """``FiringLog(interval=1.0)``: an event's firing is logged at most once per `interval` (``/sugar/events``
    traces every one); `due(event, now)` gives None (not this one) or how many firings went unlogged since
    its last line."""

    def __init__(self, interval: float = 1.0) -> None:
        self.interval = interval
        self._last: dict[str, float] = {}
        self._unlogged: dict[str, int] = {}

    def due(self, event: str, now: float) -> int | None:
        last = self._last.get(event)
        if last is not None and now - last < self.interval:
            self._unlogged[event] = self._unlogged.get(event, 0) + 1
            return None
        self._last[event] = now
        return self._unlogged.pop(event, 0)
