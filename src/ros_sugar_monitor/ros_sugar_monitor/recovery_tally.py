"""`RecoveryTally`: the recovery episodes heard on ``sugar/recoveries``, counted per component.

Pure: no rclpy, time passed in. The Monitor feeds it every ``RecoveryEpisode`` (from any source:
a component's fallbacks, its own health policy, the Launcher) and reads `of(component)` for
``/diagnostics``. Rules, per component:

- ``recoveries``: the episodes heard (one per source and episode number), ``gave_up``: those of
  them whose closing record said ``gave_up``; ``last``: the state of the latest record heard,
  ``"recovering 2 attempts"`` style while open (`episode_text`).
- Given up: the latest record heard is a closed ``gave_up``. It holds until a newer record (a new
  episode) arrives, or the component is heard healthy after it (`healthy(name, heard_at)` with
  the time of a heartbeat judged ALIVE later than the record's arrival).
"""

from __future__ import annotations

from typing import Any

import attrs

__all__ = ["RecoveryTally", "Tally", "episode_text"]


def episode_text(state: str, attempts: int, closed: bool) -> str:
    """One short phrase for an episode: ``recovering 2 attempts``, ``given up``, ``recovered``."""
    if state == "gave_up":
        return "given up"
    if closed:
        return state
    return f"{state} {attempts} attempt" + ("" if attempts == 1 else "s")


@attrs.define
class Tally:
    recoveries: int = 0
    gave_up: int = 0
    last: str = ""              # episode_text of the latest record ("" when none)
    last_source: str = ""
    given_up: bool = False
    given_up_at: float = 0.0    # when the give-up record arrived
    given_up_detail: str = ""


class RecoveryTally:
    """``RecoveryTally()``: `heard(record, now)` per RecoveryEpisode, `healthy(name, heard_at)`, `of(name)`."""

    def __init__(self) -> None:
        self._tallies: dict[str, Tally] = {}
        self._episodes: dict[tuple[str, str, int], bool] = {}  # (component, source, episode) -> closed gave_up

    def heard(self, record: Any, now: float) -> None:
        """A ``RecoveryEpisode`` (any object with its fields) received at `now`."""
        name, source, number = str(record.component), str(record.source), int(record.episode)
        tally = self._tallies.setdefault(name, Tally())
        key = (name, source, number)
        if key not in self._episodes:
            tally.recoveries += 1
            self._episodes[key] = False
        gave_up = bool(record.closed) and record.state == "gave_up"
        if gave_up and not self._episodes[key]:
            tally.gave_up += 1
            self._episodes[key] = True
        tally.last = episode_text(str(record.state), len(record.attempts), bool(record.closed))
        tally.last_source = source
        tally.given_up, tally.given_up_at = gave_up, now
        tally.given_up_detail = f"given up by the {source}" + (f": {record.detail}" if record.detail else "") \
            if gave_up else ""

    def healthy(self, name: str, heard_at: float) -> None:
        """`name` was heard healthy (judged ALIVE) at `heard_at`: a give-up heard before that is over."""
        tally = self._tallies.get(name)
        if tally is not None and tally.given_up and heard_at > tally.given_up_at:
            tally.given_up, tally.given_up_detail = False, ""

    def of(self, name: str) -> Tally:
        return self._tallies.get(name, Tally())
