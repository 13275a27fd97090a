"""`ClockWatch`: recipe time from the ROS clock, and what is wrong with that clock. Pure: times passed in.

One clock per concern (docs/time.md). Recipe timing (``data_timeout``, ``hold_for``,
``keep_event_delay``, a component's step loop) follows the node's ROS clock, so ``/clock`` when
``use_sim_time`` is on; liveness (heartbeats, the Monitor's silence and failure windows, restart
deadlines) follows the steady clock. This watch stands between the ROS clock and recipe timing:

- `recipe_time(ros)`: the ROS time plus an offset, never less than the last one given. A ROS clock
  that steps back (a simulator reset, a bag played in a loop) would make every cached message look
  newer than now and stall holds and delays; instead `jumped_back` adds the jump to the offset, so
  recipe time goes on from where the jump found it, counting the ROS seconds that pass from the new
  ROS time: durations are ROS durations, across a jump too. `clock_changed` (use_sim_time switched)
  sets the offset so that recipe time goes on from the last one given.
- `jumped_back(delta, ros, wall)`: the ROS clock stepped back by `delta` seconds to `ros`. The
  first jump of an episode gives a WARN line; jumps less than `jump_episode` wall seconds after the
  previous one are the same episode (counted, no line).
- `check(ros, wall, sim)`, every fraction of `stopped_after` on the steady clock: with sim time on,
  a ROS time that has not moved for `stopped_after` wall seconds is a stopped ``/clock``: one WARN
  line when it stops (also when no ``/clock`` ever came), one INFO line when it moves again.
- `status(ros, wall, sim)`: the level, message and values of the clock's ``/diagnostics`` status.
"""

from __future__ import annotations

from typing import Any

import attrs

from ..errors import InvalidConfig

__all__ = ["JUMP_EPISODE", "STOPPED_AFTER", "ClockLine", "ClockWatch"]

STOPPED_AFTER = 2.0  # wall seconds without a move of the ROS time, with sim time on: /clock has stopped
JUMP_EPISODE = 5.0  # wall seconds: jumps back closer than this to the previous one are one episode (one line)
_PAUSED = ("recipe timing (data_timeout, hold_for, keep_event_delay, steps) waits for it; heartbeats and "
           "health go on on the wall clock")


@attrs.frozen
class ClockLine:
    """A line to log: `level` is ``"warning"`` or ``"info"``."""

    level: str
    text: str


class ClockWatch:
    """``ClockWatch(stopped_after=STOPPED_AFTER, jump_episode=JUMP_EPISODE)``; see the module doc. Not thread-safe."""

    def __init__(self, stopped_after: float = STOPPED_AFTER, jump_episode: float = JUMP_EPISODE) -> None:
        for name, value in (("stopped_after", stopped_after), ("jump_episode", jump_episode)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise InvalidConfig(f"ClockWatch {name} must be seconds > 0, got {value!r}")
        self.stopped_after = float(stopped_after)
        self.jump_episode = float(jump_episode)
        self._offset = 0.0
        self._last: float | None = None  # the last recipe time given
        self._seen: float | None = None  # the ROS time `check` saw last, and the wall time it moved to it
        self._moved_at = 0.0
        self.stopped_since: float | None = None  # wall time the ROS time last moved, while stopped
        self.stops = 0  # stopped episodes
        self.jumps_back = 0
        self.jump_episodes = 0
        self.last_jump: tuple[float, float] | None = None  # (seconds back, ROS time after)
        self._last_jump_at: float | None = None  # wall
        self._rate_from: tuple[float, float] | None = None  # (ros, wall) of the previous status

    # --- recipe time ----------------------------------------------------------------------------
    def recipe_time(self, ros: float) -> float:
        """`ros` (seconds on the ROS clock) as recipe time: never less than the last one given (a reading
        between a jump back and its `jumped_back` stays where recipe time was)."""
        t = ros + self._offset
        if self._last is not None and t < self._last:
            return self._last
        self._last = t
        return t

    def clock_changed(self, ros: float) -> None:
        """The ROS clock is another clock from now on (use_sim_time switched), reading `ros`: recipe time goes
        on from the last one given."""
        if self._last is not None:
            self._offset = self._last - ros

    # --- reports ----------------------------------------------------------------------------------
    def jumped_back(self, delta: float, ros: float, wall: float) -> ClockLine | None:
        """The ROS clock stepped back `delta` (> 0) seconds to `ros` at `wall`: a line if a new episode."""
        self._offset += delta
        self.jumps_back += 1
        self.last_jump = (delta, ros)
        previous, self._last_jump_at = self._last_jump_at, wall
        self._seen, self._moved_at = ros, wall  # a jump is a move
        if previous is not None and wall - previous < self.jump_episode:
            return None
        self.jump_episodes += 1
        return ClockLine("warning", f"/clock jumped back {delta:.3f} s, to {ros:.3f} s: recipe timing does not go "
                                    "back with it (holds, delays and data ages go on counting from where they were)")

    def check(self, ros: float, wall: float, sim: bool) -> ClockLine | None:
        """Whether the ROS clock stopped or moved again (see the module doc); `sim`: use_sim_time is on."""
        if not sim:  # the system clock: it does not stop
            self._seen = None
            if self.stopped_since is None:
                return None
            self.stopped_since = None
            return ClockLine("info", "use_sim_time is off: the ROS clock is the system clock again")
        if self._seen is None or ros != self._seen:
            was_stopped, first = self.stopped_since, self._seen is None
            self._seen, self._moved_at, self.stopped_since = ros, wall, None
            if was_stopped is not None and not first:
                return ClockLine("info", f"/clock moves again, at {ros:.3f} s, after {wall - was_stopped:.1f} s "
                                         "stopped")
            return None
        if self.stopped_since is not None or wall - self._moved_at < self.stopped_after:
            return None
        self.stopped_since = self._moved_at
        self.stops += 1
        still = wall - self._moved_at
        if ros == 0.0:
            return ClockLine("warning", f"use_sim_time is on but no /clock has come for {still:.1f} s: {_PAUSED}")
        return ClockLine("warning", f"/clock stopped at {ros:.3f} s: it has not moved for {still:.1f} s "
                                    f"(simulator paused?): {_PAUSED}")

    def status(self, ros: float, wall: float, sim: bool) -> tuple[str, str, dict[str, Any]]:
        """(``"OK"`` or ``"WARN"``, message, values) for ``/diagnostics``: WARN while stopped, and for
        `jump_episode` seconds after a jump back."""
        rate = ""
        if self._rate_from is not None and wall > self._rate_from[1]:
            rate = f"{(ros - self._rate_from[0]) / (wall - self._rate_from[1]):.3f}"
        self._rate_from = (ros, wall)
        jump = "" if self.last_jump is None else f"{self.last_jump[0]:.3f} s back, to {self.last_jump[1]:.3f} s"
        values = {"use_sim_time": sim, "ros_time_s": f"{ros:.3f}", "ros_s_per_wall_s": rate,
                  "stopped_for_s": "" if self.stopped_since is None else f"{wall - self.stopped_since:.1f}",
                  "stops": self.stops, "jumps_back": self.jumps_back, "last_jump_back": jump}
        if not sim:
            return "OK", "system time (use_sim_time is off)", values
        if self.stopped_since is not None:
            return "WARN", f"/clock stopped at {ros:.3f} s for {wall - self.stopped_since:.1f} s", values
        if self._last_jump_at is not None and wall - self._last_jump_at < self.jump_episode:
            return "WARN", f"/clock jumped back ({jump}; {self.jumps_back} jump(s) back in all)", values
        return "OK", f"/clock at {ros:.3f} s", values
