"""`HealthWatch`: the Monitor's view of every component's heartbeat, and when to restart one.

Pure: no rclpy, time passed in. The Monitor owns one, feeds it each ``ComponentStatus`` from
``<name>/status`` with `heard`, reads `verdicts` for ``/diagnostics``, and runs what
`due_restarts` gives (reporting each outcome with `restart_done`); `wake_at` says when to look
again, so a silence is seen when it starts, without polling.

Verdict of one component (`Health`), at time ``now``:

- ``STOPPED``: stopped on purpose (`stopped`); nothing is expected of it until `started`.
- ``STARTING``: not heard since it was started, or heard but not yet active, within
  ``policy.start_grace``.
- ``NEVER_HEARD``: not heard since it was started, past ``policy.start_grace``.
- ``SILENT``: its last heartbeat is ``heartbeat_timeout`` old or older: hung or dead.
- ``UNREACHABLE``: SILENT, for a component of another host (``remote``): dead or cut off by the
  network, which nobody here can tell; never a trouble (no restart: its host's agent respawns a
  crash; docs/multihost.md).
- ``INACTIVE``: heard in time, but its lifecycle state (``ComponentStatus.lifecycle_state``) is
  not ``active`` (a process left unconfigured, a component finalized), past the start grace:
  a HEALTHY heartbeat alone is not health. Not a trouble by itself (a component deactivated by
  an outside lifecycle tool stays so); within an episode it is (the restarts aim at active).
- ``FAILED``: heard in time, reporting a failure level (any `StatusLevel` but HEALTHY).
- ``ALIVE``: heard in time, HEALTHY, and active (or its lifecycle state not said).

Restart policy (`RestartPolicy`), per component, in *episodes*:

1. Trouble is NEVER_HEARD, SILENT, or *failing over the window*: failure heartbeats covering
   ``failure_timeout`` seconds or more of the last ``failure_window`` seconds (default: twice
   ``failure_timeout``), whatever HEALTHY heartbeats came between them, so a flapping component
   is in trouble too (``failure_timeout`` ``None``: a reported failure is left to the
   component's own fallbacks). A failure heartbeat at t covers [t, next heartbeat), at most
   ``heartbeat_timeout`` (past that the component is SILENT). Hysteresis: once failing, it stays
   failing (verdict FAILED, even between failure heartbeats) until its failing time in the window
   is below half of ``failure_timeout``. ComponentStatus does not say whether the fallbacks gave
   up; a failure that lasts is taken to mean they did.
2. In trouble, the first restart of an episode is a lifecycle restart (``LIFECYCLE``:
   deactivate, activate); every later one a process respawn (``RESPAWN``), or again a
   lifecycle restart where respawning is not possible (``respawn=False``, one process).
3. A restart gets ``lifecycle_deadline`` / ``respawn_deadline`` seconds to help: the
   component must be ALIVE by then. Until then no other restart is given; at the deadline,
   a component that is not ALIVE (whatever it is) gets the next one. A restart reported
   failed (`restart_done(restart, False, now)`) is judged at once.
4. Restart k+1 of an episode also waits ``backoff.delay(k)`` after restart k.
5. At most ``max_retries`` restarts per episode (``None``: no limit); then the watch gives
   up on it (``Verdict.gave_up``, its detail saying why) and gives no more restarts.
   A restart starts the window anew: the new run is judged by itself.
6. ALIVE without a break for ``stable_after`` seconds ends the episode: the count, the
   back-off and a give-up are forgotten, so the next trouble starts again at step 2.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Collection, Mapping
from typing import Any

import attrs

from ros_sugar.core import Backoff, StatusLevel
from ros_sugar.errors import InvalidConfig, SugarError

__all__ = ["Health", "HealthWatch", "Restart", "RestartKind", "RestartPolicy", "UnknownComponent", "Verdict"]


class UnknownComponent(SugarError, LookupError):
    """A component name the watch was not given."""


class Health(enum.Enum):
    ALIVE = "alive"
    FAILED = "failed"
    SILENT = "silent"
    NEVER_HEARD = "never_heard"
    STARTING = "starting"
    STOPPED = "stopped"
    INACTIVE = "inactive"
    UNREACHABLE = "unreachable"  # a component of another host, silent: dead or cut off, nobody can tell


class RestartKind(enum.Enum):
    LIFECYCLE = "lifecycle"  # lifecycle_msgs ChangeState: deactivate, then activate
    RESPAWN = "respawn"      # the Launcher stops the process and starts it again


def _seconds(_inst: Any, attribute: attrs.Attribute[Any], value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < math.inf):
        raise InvalidConfig(f"RestartPolicy.{attribute.name} must be a finite number of seconds > 0, got {value!r}")


def _optional_seconds(inst: Any, attribute: attrs.Attribute[Any], value: Any) -> None:
    if value is not None:
        _seconds(inst, attribute, value)


def _retries(_inst: Any, _attribute: Any, value: Any) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
        raise InvalidConfig(f"RestartPolicy.max_retries must be an int >= 0 or None (no limit), got {value!r}")


def _window(inst: Any, attribute: attrs.Attribute[Any], value: Any) -> None:
    if value is None:
        return
    _seconds(inst, attribute, value)
    if inst.failure_timeout is not None and value < inst.failure_timeout:
        raise InvalidConfig(f"RestartPolicy.failure_window must be at least failure_timeout "
                            f"({inst.failure_timeout:g} s), got {value!r}")


@attrs.frozen
class RestartPolicy:
    """How the Monitor restarts a component in trouble; see the module doc for the rules.
    ``failure_window`` None: twice ``failure_timeout``."""

    start_grace: float = attrs.field(default=10.0, validator=_seconds)
    failure_timeout: float | None = attrs.field(default=30.0, validator=_optional_seconds)
    lifecycle_deadline: float = attrs.field(default=5.0, validator=_seconds)
    respawn_deadline: float = attrs.field(default=15.0, validator=_seconds)
    respawn: bool = attrs.field(default=True, validator=attrs.validators.instance_of(bool))
    max_retries: int | None = attrs.field(default=3, validator=_retries)
    backoff: Backoff = attrs.field(factory=lambda: Backoff(initial=1.0, factor=2.0, max_delay=30.0),
                                   validator=attrs.validators.instance_of(Backoff))
    stable_after: float = attrs.field(default=30.0, validator=_seconds)
    failure_window: float | None = attrs.field(default=None, validator=_window)

    @property
    def window(self) -> float:
        """The window failing time is counted over (seconds; inf without a failure_timeout)."""
        if self.failure_timeout is None:
            return math.inf
        return self.failure_window if self.failure_window is not None else 2.0 * self.failure_timeout

    def deadline(self, kind: RestartKind) -> float:
        return self.lifecycle_deadline if kind is RestartKind.LIFECYCLE else self.respawn_deadline


@attrs.frozen
class Restart:
    """Restart `component` this way now: restart number `attempt` of its episode, for `reason`."""

    component: str
    kind: RestartKind
    attempt: int
    reason: str


@attrs.frozen
class Verdict:
    """One component at one time. `age`: seconds since its last heartbeat (None: never heard);
    `level`/`msg`: what it last reported; `lifecycle`: the lifecycle state it last said ("" not said);
    `restarts`: given over its whole life; `attempts`: in
    the current episode; `detail`: one line for diagnostics."""

    component: str
    health: Health
    age: float | None
    level: StatusLevel
    msg: str
    lifecycle: str
    restarts: int
    attempts: int
    gave_up: bool
    detail: str


@attrs.define
class _Watched:
    name: str
    timeout: float
    expected_at: float                  # started (or restarted by someone else) at
    last_heard: float | None = None
    level: StatusLevel = StatusLevel.HEALTHY
    msg: str = ""
    lifecycle: str = ""                 # the lifecycle state it last said ("": not said)
    failing_since: float | None = None  # first failure heartbeat of the run going on (None: not failing now)
    segments: list[tuple[float, float]] = attrs.Factory(list)  # failing runs that ended, within the window
    failing: bool = False               # judged failing over the window (with hysteresis)
    fail_level: StatusLevel = StatusLevel.HEALTHY  # the last failure heard, for the detail line
    fail_msg: str = ""
    ok_since: float | None = None       # first HEALTHY heartbeat of an unbroken run
    stopped: bool = False
    restarts: int = 0
    attempts: int = 0
    gave_up: bool = False
    gave_up_why: str = ""
    judge_at: float | None = None       # the last restart must have helped by then
    not_before: float = -math.inf       # back-off
    last_kind: RestartKind | None = None
    unhelped: bool = False              # the last restart's deadline passed and it was not ALIVE
    instance: str = ""                  # the process instance counted ("": none announced or heard yet)

    def forget_failures(self) -> None:
        """The window starts anew (a restart, a new process): the next run is judged by itself."""
        self.failing_since, self.failing = None, False
        self.segments.clear()

    def forget_heartbeats(self, now: float) -> None:
        """As if just started at `now`: nothing heard, the start grace again, no verdict pending."""
        self.expected_at, self.stopped, self.judge_at, self.unhelped = now, False, None, False
        self.last_heard, self.level, self.msg, self.ok_since = None, StatusLevel.HEALTHY, "", None
        self.lifecycle = ""
        self.forget_failures()


_EPSILON = 1e-9  # seconds: float sums of failing time that reach the threshold up to rounding do reach it


def _timeout(name: Any, value: Any) -> float:
    if not isinstance(name, str) or not name:
        raise InvalidConfig(f"HealthWatch: a component name must be a non-empty string, got {name!r}")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < math.inf):
        raise InvalidConfig(f"component '{name}': heartbeat_timeout must be a finite number of seconds > 0, "
                            f"got {value!r}")
    return float(value)


def _level(value: StatusLevel | int) -> tuple[StatusLevel, str]:
    """A reported level, and a note when it is not one of ours (a failure of no specific level)."""
    try:
        return StatusLevel(value), ""
    except ValueError:
        return StatusLevel.GENERAL_FAILURE, f"unknown status level {value!r}; "


class HealthWatch:
    """``HealthWatch({name: heartbeat_timeout}, started_at=now, policy=RestartPolicy())``."""

    def __init__(self, components: Mapping[str, float], *, started_at: float,
                 policy: RestartPolicy | None = None, remote: Collection[str] = ()) -> None:
        self.remote = frozenset(remote)  # components of another host: silent is UNREACHABLE, never restarted
        if not isinstance(components, Mapping):
            raise InvalidConfig(f"HealthWatch takes a mapping name -> heartbeat_timeout, got {components!r}")
        if policy is not None and not isinstance(policy, RestartPolicy):
            raise InvalidConfig(f"HealthWatch policy must be a RestartPolicy, got {policy!r}")
        self.policy = policy or RestartPolicy()
        self._watched = {name: _Watched(name, _timeout(name, t), started_at) for name, t in components.items()}

    @property
    def components(self) -> tuple[str, ...]:
        return tuple(self._watched)

    def _get(self, name: str) -> _Watched:
        watched = self._watched.get(name)
        if watched is None:
            raise UnknownComponent(f"component '{name}' is not watched; watched: {', '.join(self._watched) or 'none'}")
        return watched

    # --- what the Monitor reports -------------------------------------------------------------
    def heard(self, name: str, level: StatusLevel | int, msg: str, now: float, instance: str = "",
              lifecycle: str = "") -> bool:
        """A ComponentStatus from `name` (a level outside StatusLevel counts as GENERAL_FAILURE), published
        by process `instance` in lifecycle state `lifecycle` ("": not said). Only the expected instance counts
        (the one `started` announced, else the
        first non-empty one heard); a status of another non-empty instance (a stale process, a spoofer) is
        ignored: False. An empty `instance` (a publisher that does not say) counts."""
        c = self._get(name)
        if instance:
            if not c.instance:
                c.instance = instance
            elif instance != c.instance:
                return False
        level, note = _level(level)
        unbroken = c.last_heard is not None and now < c.last_heard + c.timeout
        if c.failing_since is not None and (level is StatusLevel.HEALTHY or not unbroken):
            assert c.last_heard is not None
            c.segments.append((c.failing_since, now if unbroken else c.last_heard + c.timeout))
            c.failing_since = None
        c.lifecycle = lifecycle
        if level is StatusLevel.HEALTHY and lifecycle in ("", "active"):
            if c.ok_since is None or not unbroken:
                c.ok_since = now
        elif level is StatusLevel.HEALTHY:
            c.ok_since = None
        else:
            c.ok_since = None
            c.fail_level, c.fail_msg = level, note + msg
            if c.failing_since is None and self.policy.failure_timeout is not None:
                c.failing_since = now
        c.last_heard, c.level, c.msg = now, level, note + msg
        self._prune(c, now)
        return True

    def expected_instance(self, name: str) -> str:
        """The process instance of `name` whose heartbeats count ("" when none is known yet)."""
        return self._get(name).instance

    def started(self, name: str, now: float, instance: str = "") -> None:
        """`name` was (re)started from outside the watch (bringup, a Launcher respawn), as process
        `instance` ("" when not said): from now on only that instance's heartbeats count (a new id
        replaces the old; none said: the first heard is adopted). It gets the start grace again and what
        it said before is forgotten; its episode goes on, but the verdict pending on the last restart is
        dropped (a new process is judged by its own start grace)."""
        c = self._get(name)
        if instance:
            c.instance = instance
        elif c.last_heard is not None or c.stopped:
            c.instance = ""  # a new process of unknown id: adopt the first heard
        if c.last_heard is None and not c.stopped and c.expected_at < now:
            # announced again before it was ever heard since the last start (a crash loop, or a spoofed
            # announcement on the graph): the grace it has is not extended
            return
        c.forget_heartbeats(now)

    def resumed(self, now: float) -> None:
        """The watch was not fed for a while (the Monitor was frozen): what it concluded on that stale view
        is dropped. Every component not stopped gets the start grace again from `now`, as if just started
        (pending restart judgements dropped, heartbeats and failing time forgotten); episodes, their
        counts and back-off, and the expected instances are kept."""
        for c in self._watched.values():
            if not c.stopped:
                c.forget_heartbeats(now)

    def stopped(self, name: str) -> None:
        """`name` was stopped on purpose: STOPPED, and never restarted, until `started`."""
        c = self._get(name)
        c.stopped, c.judge_at = True, None

    def restart_done(self, restart: Restart, success: bool, now: float) -> None:
        """The outcome of a restart `due_restarts` gave. A failure is judged at once (the next restart
        is then due, after its back-off); a success still has to show as ALIVE by the deadline. The
        outcome of an older restart than the component's last is ignored."""
        c = self._get(restart.component)
        if not success and restart.attempt == c.attempts and c.judge_at is not None:
            c.judge_at = min(c.judge_at, now)

    # --- what the watch answers ---------------------------------------------------------------
    def verdict(self, name: str, now: float) -> Verdict:
        c = self._get(name)
        self._settle(c, now)
        health = self._health(c, now)
        age = None if c.last_heard is None else now - c.last_heard
        return Verdict(c.name, health, age, c.level, c.msg, c.lifecycle, c.restarts, c.attempts, c.gave_up,
                       self._detail(c, health, now))

    def verdicts(self, now: float) -> list[Verdict]:
        """One Verdict per component, in the order they were given."""
        return [self.verdict(name, now) for name in self._watched]

    def due_restarts(self, now: float) -> list[Restart]:
        """The restarts to do now (at most one per component); the Monitor runs each one and reports
        it with `restart_done`."""
        due = []
        for c in self._watched.values():
            self._settle(c, now)
            restart = self._due(c, now)
            if restart is not None:
                due.append(restart)
        return due

    def wake_at(self, now: float) -> float | None:
        """The earliest time after `now` at which a verdict or `due_restarts` may change without a new
        heartbeat (a silence starts, a grace, deadline, back-off or stable period ends), or None."""
        times = []
        for c in self._watched.values():
            if c.stopped:
                continue
            times.append(c.expected_at + self.policy.start_grace if c.last_heard is None
                         else c.last_heard + c.timeout)
            times += self._window_changes(c, now)
            if c.judge_at is not None:
                times.append(c.judge_at)
            times.append(c.not_before)
            if (c.attempts or c.gave_up) and c.ok_since is not None:
                times.append(c.ok_since + self.policy.stable_after)
        later = [t for t in times if t > now]
        return min(later) if later else None

    # --- internals ----------------------------------------------------------------------------
    def _failing_time(self, c: _Watched, now: float) -> float:
        """Seconds of failure heartbeats within the window ending at `now` (module doc, step 1)."""
        low = now - self.policy.window
        total = sum(max(0.0, min(end, now) - max(start, low)) for start, end in c.segments)
        if c.failing_since is not None and c.last_heard is not None:
            total += max(0.0, min(now, c.last_heard + c.timeout) - max(c.failing_since, low))
        return total

    def _prune(self, c: _Watched, now: float) -> None:
        low = now - self.policy.window
        while c.segments and c.segments[0][1] <= low:
            c.segments.pop(0)

    def _judge_window(self, c: _Watched, now: float) -> float:
        """Update `c.failing` (hysteresis: on at failure_timeout, off below half of it); the failing time."""
        threshold = self.policy.failure_timeout
        if threshold is None:
            c.failing = False
            return 0.0
        self._prune(c, now)
        failing = self._failing_time(c, now)
        if not c.failing and failing >= threshold - _EPSILON:
            c.failing = True
        elif c.failing and failing < threshold / 2:
            c.failing = False
        return failing

    def _window_changes(self, c: _Watched, now: float) -> list[float]:
        """When the window judgement may change next: failing time grows and falls at most 1 s a second,
        so the deficit (or the surplus over the release level) from `now` is never late; waking early is
        harmless (a new look re-arms it)."""
        threshold = self.policy.failure_timeout
        if threshold is None:
            return []
        failing = self._judge_window(c, now)
        if not c.failing and c.failing_since is not None:
            return [now + max(threshold - failing, _EPSILON)]
        if c.failing and failing >= threshold / 2:
            return [now + failing - threshold / 2 + _EPSILON]
        return []

    def _health(self, c: _Watched, now: float) -> Health:
        if c.stopped:
            return Health.STOPPED
        if c.last_heard is None:
            return Health.STARTING if now < c.expected_at + self.policy.start_grace else Health.NEVER_HEARD
        if now >= c.last_heard + c.timeout:
            return Health.UNREACHABLE if c.name in self.remote else Health.SILENT
        if c.level is not StatusLevel.HEALTHY or c.failing:
            return Health.FAILED
        if c.lifecycle not in ("", "active"):
            return Health.STARTING if now < c.expected_at + self.policy.start_grace else Health.INACTIVE
        return Health.ALIVE

    def _detail(self, c: _Watched, health: Health, now: float) -> str:
        if health is Health.STOPPED:
            text = "stopped on purpose"
        elif c.last_heard is None:
            text = f"not heard in {now - c.expected_at:.1f} s since start (grace {self.policy.start_grace:g} s)"
        elif health in (Health.SILENT, Health.UNREACHABLE):
            text = f"no heartbeat for {now - c.last_heard:.1f} s (heartbeat_timeout {c.timeout:g} s)"
        elif health is Health.FAILED and c.failing:
            text = (f"failing {self._failing_time(c, now):.1f} s of the last {self.policy.window:g} s "
                    f"(failure_timeout {self.policy.failure_timeout:g} s), last reported {c.fail_level.name}"
                    + (f": {c.fail_msg}" if c.fail_msg else "")
                    + ("" if c.level is not StatusLevel.HEALTHY else "; healthy heartbeats between failures"))
        elif health is Health.INACTIVE or (health is Health.STARTING and c.lifecycle):
            text = f"heartbeat HEALTHY but lifecycle {c.lifecycle}, not active"
        elif health is Health.FAILED:
            since = c.failing_since if c.failing_since is not None else now
            text = f"reports {c.level.name} for {now - since:.1f} s" + (f": {c.msg}" if c.msg else "")
        else:
            text = "healthy"
        if c.gave_up:
            text += f"; gave up after {c.attempts} restart(s), in trouble still: {c.gave_up_why}"
        return text

    def _trouble(self, c: _Watched, health: Health, now: float) -> str | None:
        """Why `c` needs a restart now, or None."""
        if health in (Health.NEVER_HEARD, Health.SILENT):
            return self._detail(c, health, now)
        if health is Health.FAILED and c.failing:
            return self._detail(c, health, now)
        if health is Health.INACTIVE and c.attempts:  # in an episode, the restarts aim at active
            return self._detail(c, health, now)
        return None

    def _settle(self, c: _Watched, now: float) -> None:
        """Judge the window; end the episode after a stable period (module doc, steps 1 and 6)."""
        self._judge_window(c, now)
        if ((c.attempts or c.gave_up) and (c.judge_at is None or now >= c.judge_at) and c.ok_since is not None
                and now >= c.ok_since + self.policy.stable_after and self._health(c, now) is Health.ALIVE):
            c.attempts, c.gave_up, c.not_before, c.last_kind, c.unhelped = 0, False, -math.inf, None, False
            c.gave_up_why = ""
            c.judge_at = None

    def _due(self, c: _Watched, now: float) -> Restart | None:
        health = self._health(c, now)
        if health is Health.STOPPED or c.gave_up:
            return None
        reason = self._trouble(c, health, now)
        if c.judge_at is not None:
            if now < c.judge_at:
                return None  # the last restart still has time to help
            c.judge_at = None
            c.unhelped = health not in (Health.ALIVE, Health.STARTING)
        if health is Health.ALIVE:
            c.unhelped = False
        elif reason is None and c.unhelped:
            assert c.last_kind is not None
            reason = f"{health.value} after the {c.last_kind.value} restart: {self._detail(c, health, now)}"
        if reason is None or now < c.not_before:
            return None
        limit = self.policy.max_retries
        if limit is not None and c.attempts >= limit:
            c.gave_up, c.gave_up_why = True, reason
            return None
        c.attempts += 1
        c.restarts += 1
        kind = RestartKind.RESPAWN if c.attempts > 1 and self.policy.respawn else RestartKind.LIFECYCLE
        c.last_kind, c.unhelped = kind, False
        c.judge_at = now + self.policy.deadline(kind)
        c.not_before = now + self.policy.backoff.delay(c.attempts)
        c.forget_failures()
        return Restart(c.name, kind, c.attempts, reason)
