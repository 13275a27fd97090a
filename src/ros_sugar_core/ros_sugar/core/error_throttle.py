"""`ErrorThrottle`: one log line per distinct error per interval, with a count. Pure: time passed in.

A step that raises at 50 Hz must not write 50 lines a second. Errors are the same when they
have the same key (the caller's choice: an exception's type and the place it was raised,
so that a message that varies with the data, "value 3.2 out of range", still counts as one
error). The first occurrence is logged at once; later ones within ``interval`` seconds are
counted, and the next line after the interval says how many were held back.
"""

from __future__ import annotations

from collections.abc import Hashable

import attrs

from ..errors import InvalidConfig


@attrs.define
class _Seen:
    logged_at: float
    held: int = 0


class ErrorThrottle:
    """``line = throttle.admit(key, text, now)``: the line to log now, or None to stay quiet."""

    def __init__(self, interval: float = 5.0, max_keys: int = 256) -> None:
        if not interval > 0:
            raise InvalidConfig(f"ErrorThrottle interval must be > 0 seconds, got {interval!r}")
        self.interval = interval
        self.max_keys = max_keys
        self._seen: dict[Hashable, _Seen] = {}

    def admit(self, key: Hashable, text: str, now: float) -> str | None:
        seen = self._seen.get(key)
        if seen is None:
            if len(self._seen) >= self.max_keys:  # forget the oldest: memory stays bounded
                del self._seen[next(iter(self._seen))]
            self._seen[key] = _Seen(now)
            return text
        if now - seen.logged_at < self.interval:
            seen.held += 1
            return None
        held, since = seen.held, now - seen.logged_at
        seen.held, seen.logged_at = 0, now
        if held:
            return f"{text} (and {held} more like it in the {since:.1f}s since the last report)"
        return text
