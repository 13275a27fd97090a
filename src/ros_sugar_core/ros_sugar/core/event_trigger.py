"""`EventTrigger`: when an event fires, given its condition's truth over time. Pure and clock-free.

The Monitor feeds it ``update(now, truth)`` after each evaluation; it answers whether the
event fires now. Semantics (docs/design.md):

- ``hold_for``: the condition counts as true only once it has been TRUE without a break
  for that long (debounce); FALSE or UNKNOWN restarts the wait. `wake_at` tells when to
  re-evaluate if no message arrives meanwhile.
- ``on_change``: fire on each transition into (held) TRUE; before the first evaluation the
  state counts as not-true, so a condition true at its first evaluation fires once.
  Without it, fire on every evaluation that is (held) TRUE.
- ``keep_event_delay``: after a firing, suppress firings for that many seconds.
- ``handle_once``: fire at most once until `reset()` (one bringup).
"""

from __future__ import annotations

import attrs


@attrs.define
class EventTrigger:
    on_change: bool = False
    handle_once: bool = False
    keep_event_delay: float = 0.0
    hold_for: float = 0.0
    fired: int = attrs.field(default=0, init=False)
    _true_since: float | None = attrs.field(default=None, init=False)
    _was_true: bool = attrs.field(default=False, init=False)
    _last_fire: float | None = attrs.field(default=None, init=False)

    def update(self, now: float, truth: bool | None) -> bool:
        """Step with the condition's truth (True, False, None=unknown) at time `now`; True: fire."""
        if truth is True:
            if self._true_since is None:
                self._true_since = now
            active = now - self._true_since >= self.hold_for
        else:
            self._true_since = None
            active = False
        rising = active and not self._was_true
        self._was_true = active
        if not (rising if self.on_change else active):
            return False
        if self.handle_once and self.fired:
            return False
        if self._last_fire is not None and now - self._last_fire < self.keep_event_delay:
            return False
        self._last_fire = now
        self.fired += 1
        return True

    @property
    def wake_at(self) -> float | None:
        """When the hold would complete, if the condition is TRUE and still holding; else None."""
        if self._true_since is None or self._was_true or self.hold_for <= 0:
            return None
        return self._true_since + self.hold_for

    # --- read-only views (the Monitor's event-state snapshot: ros_sugar_monitor.event_states) ----
    @property
    def true_since(self) -> float | None:
        """When the condition became TRUE without a break since (None: not TRUE at the last update)."""
        return self._true_since

    @property
    def active(self) -> bool:
        """Whether the last update saw the condition (held) TRUE: an ``on_change`` event waits for a falling edge."""
        return self._was_true

    @property
    def last_fire(self) -> float | None:
        """When it last fired (None: never since the last reset)."""
        return self._last_fire

    def reset(self) -> None:
        """Forget everything (a new bringup): edges, hold, throttle and the once-flag."""
        self.fired = 0
        self._true_since = None
        self._was_true = False
        self._last_fire = None
