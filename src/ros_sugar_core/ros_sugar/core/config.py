"""Component configuration as validated attrs value objects (JSON-friendly for multi-process)."""

from __future__ import annotations

from typing import Any, TypeVar

import attrs

from .._shown import shown
from ..errors import InvalidConfig
from ..limits import MAX_SECONDS as _MAX_SECONDS
from ..limits import finite_real


def _finite(name: str, value: Any, expected: str) -> float:
    """`value` as a finite float, or InvalidConfig saying what was `expected`."""
    number = finite_real(value)
    if number is None:
        raise InvalidConfig(f"{name} must be {expected}, got {shown(value)}")
    return number


def _positive(_inst: Any, attribute: attrs.Attribute[float], value: Any) -> None:
    """A rate in Hz or a duration in seconds: finite, > 0, and a wait a thread can do."""
    expected = f"a finite number > 0 and <= {_MAX_SECONDS:.0f}"
    if not 0 < _finite(attribute.name, value, expected) <= _MAX_SECONDS:
        raise InvalidConfig(f"{attribute.name} must be {expected}, got {shown(value)}")


def _at_least_one(_inst: Any, attribute: attrs.Attribute[float], value: Any) -> None:
    """A growth factor: finite, >= 1."""
    if _finite(attribute.name, value, "a finite number >= 1") < 1:
        raise InvalidConfig(f"{attribute.name} must be a finite number >= 1, got {shown(value)}")


@attrs.frozen
class Backoff:
    """Delay before retry k (k = 1, 2, ...) of a failing fallback: min(initial * factor**(k-1), max_delay)."""

    initial: float = attrs.field(default=0.1, validator=_positive)
    factor: float = attrs.field(default=2.0, validator=_at_least_one)
    max_delay: float = attrs.field(default=5.0, validator=_positive)

    def delay(self, failures: int) -> float:
        """Seconds to wait after `failures` consecutive failed attempts (0 failures: no wait)."""
        if failures <= 0:
            return 0.0
        try:
            delay = self.initial * self.factor ** min(failures - 1, 64)
        except OverflowError:  # factor ** k beyond any float: far past max_delay
            return self.max_delay
        return min(delay, self.max_delay)


def _non_negative(_inst: Any, attribute: attrs.Attribute[float], value: Any) -> None:
    """A duration that may be 0 (off): finite, >= 0, and a wait a thread can do."""
    expected = f"a finite number >= 0 and <= {_MAX_SECONDS:.0f}"
    if not 0 <= _finite(attribute.name, value, expected) <= _MAX_SECONDS:
        raise InvalidConfig(f"{attribute.name} must be {expected}, got {shown(value)}")


def _count(_inst: Any, attribute: attrs.Attribute[int], value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InvalidConfig(f"{attribute.name} must be an int >= 1, got {shown(value)}")


_T = TypeVar("_T")


def _convert(cls: type[_T], field: str, value: Any) -> _T:
    """`value` as a `cls`: one already, or the dict of its fields (as JSON gives it)."""
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        try:
            return cls(**value)
        except TypeError as exc:
            raise InvalidConfig(f"{field}: {exc}") from exc
    raise InvalidConfig(f"{field} must be a {cls.__name__}, got {shown(value)}")


def _to_backoff(value: Any) -> Backoff:
    return _convert(Backoff, "fallback_backoff", value)


def _to_episode_backoff(value: Any) -> Backoff:
    return _convert(Backoff, "recovery.episode_backoff", value)


@attrs.frozen
class RecoveryPolicy:
    """How a component's fallback chain judges its recoveries (rules in `ros_sugar.core.fallbacks`).

    - ``verify_for``: an attempt that returns True is a success only once the component has stayed
      HEALTHY and ACTIVE this long after it (0: at once, Sugarcoat's rule); a failure inside the
      window is a failed attempt of the same episode. A `Fallback` may set its own.
    - ``episode_backoff``: the wait before the first attempt of episode k+1 when episode k ended less
      than ``stable_after`` before it failed again (a flapping component); ``stable_after`` healthy
      seconds forget the streak.
    - ``max_episodes`` in ``episode_window`` seconds: the intensity limit. One episode more gives up
      (``on_giveup`` runs, the record says why) and the chain stays given up until the component
      has been healthy for ``stable_after`` or is restarted from outside.
    """

    verify_for: float = attrs.field(default=3.0, validator=_non_negative)
    episode_backoff: Backoff = attrs.field(factory=lambda: Backoff(initial=1.0, factor=2.0, max_delay=60.0),
                                           converter=_to_episode_backoff)
    stable_after: float = attrs.field(default=60.0, validator=_positive)
    max_episodes: int = attrs.field(default=5, validator=_count)
    episode_window: float = attrs.field(default=60.0, validator=_positive)


def _to_recovery(value: Any) -> RecoveryPolicy:
    return _convert(RecoveryPolicy, "recovery", value)


def _optional_positive(_inst: Any, attribute: Any, value: Any) -> None:
    if value is not None:
        _positive(_inst, attribute, value)


def _optional_identifier(_inst: Any, attribute: Any, value: Any) -> None:
    if value is not None and not (isinstance(value, str) and value.isidentifier() and not value.startswith("_")):
        raise InvalidConfig(f"{attribute.name} must be the name of a @component_action (or None), got {value!r:.60}")


@attrs.frozen
class BaseComponentConfig:
    """Rates in Hz, times in seconds.

    - ``loop_rate``: how often `_execution_step` runs while ACTIVE.
    - ``status_rate``: the steady rate of ``<name>/status`` (the heartbeat).
    - ``heartbeat_timeout``: silence after which a watcher may call the component hung;
      must leave room for at least two heartbeats.
    - ``fallback_backoff``: spacing of fallback retries.
    - ``fallback_rate``: how often the component checks whether a fallback is due (Sugarcoat's
      ``fallback_rate``); cheap, so fast by default.
    - ``action_timeout``: the deadline of one fallback action, ``execute_method`` call or
      lifecycle transition requested over ROS (and how long a built-in waits for a service).
    - ``step_timeout``: a `_execution_step` running longer is reported as a component-level
      failure ("step hung for N s") while it goes on.
    - ``recovery``: how recoveries are judged (`RecoveryPolicy`: verification window, episode
      back-off, intensity limit).
    - ``monitor_timeout``: the reverse heartbeat (`core.monitor_silence`): not hearing the Monitor
      for that long, the component runs its ``safe_state`` method (a @component_action name), and
      ``safe_state_exit`` when the Monitor is heard again; None (the default): nothing.
    """

    loop_rate: float = attrs.field(default=10.0, validator=_positive)
    status_rate: float = attrs.field(default=5.0, validator=_positive)
    heartbeat_timeout: float = attrs.field(default=1.0, validator=_positive)
    fallback_backoff: Backoff = attrs.field(factory=Backoff, converter=_to_backoff)
    fallback_rate: float = attrs.field(default=50.0, validator=_positive)
    action_timeout: float = attrs.field(default=5.0, validator=_positive)
    step_timeout: float = attrs.field(default=3.0, validator=_positive)
    recovery: RecoveryPolicy = attrs.field(factory=RecoveryPolicy, converter=_to_recovery)
    monitor_timeout: float | None = attrs.field(default=None, validator=_optional_positive)
    safe_state: str | None = attrs.field(default=None, validator=_optional_identifier)
    safe_state_exit: str | None = attrs.field(default=None, validator=_optional_identifier)

    def __attrs_post_init__(self) -> None:
        if self.monitor_timeout is None and (self.safe_state or self.safe_state_exit):
            raise InvalidConfig("safe_state / safe_state_exit need monitor_timeout (seconds without the "
                                "Monitor's heartbeat before the safe state)")
        if self.heartbeat_timeout < 2.0 / self.status_rate:
            raise InvalidConfig(
                f"heartbeat_timeout {self.heartbeat_timeout}s is shorter than two heartbeats at "
                f"status_rate {self.status_rate} Hz ({2.0 / self.status_rate:.3f}s)"
            )

    def to_dict(self) -> dict[str, Any]:
        return attrs.asdict(self)

    @classmethod
    def from_dict(cls, data: Any) -> BaseComponentConfig:
        if not isinstance(data, dict) or not all(isinstance(k, str) for k in data):
            raise InvalidConfig(f"component config must be an object with string keys, got {shown(data)}"[:200])
        known = {a.name for a in attrs.fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise InvalidConfig(f"unknown config field(s) {', '.join(sorted(unknown))}; "
                                f"known: {', '.join(sorted(known))}")
        return cls(**data)
