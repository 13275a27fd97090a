"""Fallbacks: how a component recovers, and `FallbackChain`, the pure state of a recovery.

Resolution (Sugarcoat's, with its gaps fixed; `RecoveryPolicy` holds the numbers):

1. A failure at a level uses that level's fallback (``on_algorithm_fail``,
   ``on_component_fail``, ``on_system_fail``); a level without one, and a general
   failure, use ``on_any_fail``. The failures from the first one to the component's
   recovery are one *episode*.
2. The fallback's actions run in order; each one up to ``max_retries`` times (``None``:
   forever, so later actions are never reached), a failed attempt being one that does not
   return True. Attempts after a failed one wait a back-off (`Backoff`: exponential, capped).
3. **A recovery is judged by what follows it.** An attempt that returns True opens a
   verification window (``verify_for``, the Fallback's or ``recovery.verify_for``): the
   component staying HEALTHY and ACTIVE through it ends the episode, recovered, and re-arms
   the chain. A failure inside the window is a failed attempt of the same episode: it uses
   a retry (Sugarcoat counts every attempt too). Becoming healthy without an attempt out
   ends the episode as well, once it has held through the same window.
4. When every action is spent, the chain gives up: ``on_giveup``'s actions run in order, each
   until it returns True, at most its ``max_retries`` times (``None``: once), then nothing
   runs until the component is healthy again (through the window).
5. **Episodes that follow each other back off.** An episode starting less than
   ``stable_after`` after the last one ended waits ``episode_backoff.delay(k)`` (the k-th
   in a row) before its first attempt; ``stable_after`` healthy seconds forget the streak.
6. **Intensity limit.** More than ``max_episodes`` episodes starting within
   ``episode_window`` seconds: the chain gives up at once (``on_giveup`` runs), and stays
   given up until the component has been healthy for ``stable_after``, or is restarted
   from outside (`rearm`). A component that its own fallback action left not ACTIVE (the
   Sugarcoat's ``shutdown``) can run no more chain actions: the chain gives up.
7. A change of failure level mid-episode moves to that level's fallback; each level keeps
   its place in the episode, so a level that flaps still spends its retries. At most one
   action runs at a time, even when the health flaps while one runs.
8. Every change of the episode is an `EpisodeRecord` handed to ``on_record`` (the component
   publishes it on ``sugar/recoveries``).
"""

from __future__ import annotations

import collections
import enum
import time
from collections.abc import Callable, Collection
from typing import Any

import attrs

from .. import _json as J
from .._shown import shown
from ..errors import InvalidAction, InvalidState, SerializationError
from ..limits import MAX_SECONDS, finite_real
from .action import Action, ActionKind, allowlist
from .config import Backoff, RecoveryPolicy
from .recovery_record import EpisodeRecord
from .status import StatusLevel

FALLBACK_SCHEMA = "ros_sugar/fallback"
FALLBACKS_SCHEMA = "ros_sugar/fallbacks"
VERSION = 1


def _actions(value: Any) -> tuple[Action, ...]:
    actions = tuple(value) if isinstance(value, (list, tuple)) else (value,)
    if not actions:
        raise InvalidAction("a Fallback needs at least one Action")
    for a in actions:
        if not isinstance(a, Action):
            raise InvalidAction(f"a Fallback takes Actions, got {shown(a)} ({type(a).__name__})")
    return actions


def _retries(_inst: Any, _attribute: Any, value: Any) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise InvalidAction(f"max_retries must be an int >= 1 or None (forever), got {shown(value)}")


def _verify_for(_inst: Any, _attribute: Any, value: Any) -> None:
    number = None if value is None else finite_real(value)
    if value is not None and (number is None or not 0 <= number <= MAX_SECONDS):
        raise InvalidAction(f"verify_for must be None (the component's recovery.verify_for) or a finite number "
                            f"of seconds >= 0 and <= {MAX_SECONDS:.0f}, got {shown(value)}")


@attrs.frozen
class Fallback:
    """``Fallback(action | [actions], max_retries=None, verify_for=None)``: actions tried in order, each
    up to max_retries times; a True is a success once the component stayed healthy `verify_for`
    seconds after it (None: the component's ``config.recovery.verify_for``)."""

    action: tuple[Action, ...] = attrs.field(converter=_actions)
    max_retries: int | None = attrs.field(default=None, validator=_retries)
    verify_for: float | None = attrs.field(default=None, validator=_verify_for)

    def to_dict(self) -> dict[str, Any]:
        """Schema ``ros_sugar/fallback``: the actions in order, max_retries (null: forever), verify_for
        (null: the component's)."""
        return {"schema": FALLBACK_SCHEMA, "version": VERSION, "action": [a.to_dict() for a in self.action],
                "max_retries": self.max_retries, "verify_for": self.verify_for}

    @classmethod
    def from_dict(cls, data: Any, *, allowed_functions: Collection[str] = (), where: str = "fallback") -> Fallback:
        allowlist(allowed_functions)  # a bad allowlist fails even where no function is named
        data = J.record(data, where, (*J.HEADER, "action", "max_retries", "verify_for"))
        J.schema(data, FALLBACK_SCHEMA, VERSION, where)
        actions = [Action.from_dict(a, allowed_functions=allowed_functions, where=f"{where}.action[{i}]")
                   for i, a in enumerate(J.field(data, "action", list, where))]
        try:
            return cls(actions, max_retries=J.field(data, "max_retries", (int, type(None)), where, None),
                       verify_for=J.field(data, "verify_for", (int, float, type(None)), where, None))
        except InvalidAction as exc:
            raise SerializationError(f"{where}: {exc}") from exc


def _fallback(value: Any) -> Fallback | None:
    if value is None or isinstance(value, Fallback):
        return value
    return Fallback(value)  # an Action or a list of them: tried forever, in order


_LEVEL_ATTRIBUTE = {
    StatusLevel.FAILURE_ALGORITHM_LEVEL: "on_algorithm_fail",
    StatusLevel.FAILURE_COMPONENT_LEVEL: "on_component_fail",
    StatusLevel.FAILURE_SYSTEM_LEVEL: "on_system_fail",
}
_SLOTS = ("on_any_fail", "on_component_fail", "on_algorithm_fail", "on_system_fail", "on_giveup")


@attrs.frozen
class ComponentFallbacks:
    """One optional `Fallback` per failure level, ``on_any_fail`` for the rest, ``on_giveup`` last.

    Immutable, so one object can serve several components: defaults are filled in with
    ``attrs.evolve(fallbacks, on_any_fail=...)``, never by writing into the caller's object.
    """

    on_any_fail: Fallback | None = attrs.field(default=None, converter=_fallback)
    on_component_fail: Fallback | None = attrs.field(default=None, converter=_fallback)
    on_algorithm_fail: Fallback | None = attrs.field(default=None, converter=_fallback)
    on_system_fail: Fallback | None = attrs.field(default=None, converter=_fallback)
    on_giveup: Fallback | None = attrs.field(default=None, converter=_fallback)

    def resolve(self, level: StatusLevel) -> tuple[str, Fallback | None]:
        """(slot name, fallback) that handles a failure at `level`."""
        specific = _LEVEL_ATTRIBUTE.get(level)
        if specific is not None and getattr(self, specific) is not None:
            return specific, getattr(self, specific)
        return "on_any_fail", self.on_any_fail

    def actions(self) -> list[Action]:
        return [a for slot in _SLOTS if (fb := getattr(self, slot)) is not None for a in fb.action]

    def to_dict(self) -> dict[str, Any]:
        """Schema ``ros_sugar/fallbacks``: one Fallback object (or null) per slot."""
        slots = {slot: (fb.to_dict() if (fb := getattr(self, slot)) is not None else None) for slot in _SLOTS}
        return {"schema": FALLBACKS_SCHEMA, "version": VERSION, **slots}

    @classmethod
    def from_dict(cls, data: Any, *, allowed_functions: Collection[str] = (),
                  where: str = "fallbacks") -> ComponentFallbacks:
        allowlist(allowed_functions)  # a bad allowlist fails even where no function is named
        data = J.record(data, where, (*J.HEADER, *_SLOTS))
        J.schema(data, FALLBACKS_SCHEMA, VERSION, where)
        return cls(**{slot: Fallback.from_dict(data[slot], allowed_functions=allowed_functions,
                                               where=f"{where}.{slot}")
                      for slot in _SLOTS if data.get(slot) is not None})


class Phase(enum.Enum):
    CHAIN = "chain"        # the fallback's actions are tried
    VERIFY = "verify"      # the last attempt returned True: the verification window is open
    GIVEUP = "giveup"      # on_giveup's actions run
    GAVE_UP = "gave_up"    # nothing runs until the component is healthy again


class FallbackChain:
    """Which fallback action to run, and when, for one component. Pure: time is passed in.

    Call `due(level, now)` on every tick; run the Action it returns (if any) and report the
    outcome with `done(success, now)`. While an action is out, `due` returns None. Each change
    of the episode's record (`record`, an `EpisodeRecord`) is handed to `on_record`.
    """

    def __init__(self, fallbacks: ComponentFallbacks, backoff: Backoff | None = None,
                 policy: RecoveryPolicy | None = None, *, component: str = "",
                 on_record: Callable[[EpisodeRecord], None] | None = None,
                 wall: Callable[[], float] = time.time) -> None:
        self.fallbacks = fallbacks
        self.backoff = backoff or Backoff()
        self.policy = policy or RecoveryPolicy()
        self.component = component
        self._on_record = on_record
        self._wall = wall
        self.episode = 0                      # episodes started
        self.record: EpisodeRecord | None = None  # the open episode's record
        self._starts: collections.deque[float] = collections.deque()  # episode starts in episode_window
        self._streak = 0                      # episodes in a row, each within stable_after of the last
        self._last_end: float | None = None   # when the last episode ended
        self._held = False                    # given up by the intensity limit
        self._healthy_since: float | None = None
        self._forget()

    def _forget(self) -> None:
        self._slot: str | None = None
        self.phase = Phase.CHAIN
        self._positions: dict[str, list[int]] = {}  # slot -> [action index, failed attempts of it]
        self._giveup = [0, 0]
        self.failures = 0
        self._not_before = float("-inf")
        self._returned_at = self._verify_until = float("inf")  # the last True, and the end of its window
        self.pending: Action | None = None

    def rearm(self, now: float | None = None) -> None:
        """Forget the episode, as a restart from outside does: the next failure starts from the top,
        and an intensity give-up is lifted. The episodes counted for the intensity limit and the
        episode back-off are kept: a component restarting itself through its own lifecycle service
        (which cancels as an outside request does) must not escape them."""
        if self.record is not None and not self.record.closed:
            self.record.end("cancelled", time.monotonic() if now is None else now)
            self._publish("cancelled", "ended by a lifecycle request from outside the recovery")
        if self.record is not None:
            self._last_end = time.monotonic() if now is None else now
        self.record = None
        self._held = False
        self._forget()

    @property
    def gave_up(self) -> bool:
        return self.phase is Phase.GAVE_UP or self._held

    def due(self, level: StatusLevel, now: float, *, detail: str = "", can_act: bool = True) -> Action | None:
        """The action to run now for a failure at `level` (`detail`: its message); None when healthy,
        waiting or done. `can_act` False (the component is not ACTIVE): the chain's own actions wait,
        a pending verification fails, give-up actions still run."""
        if self.pending is not None:
            return None
        if not can_act and level is StatusLevel.HEALTHY:
            level = StatusLevel.FAILURE_COMPONENT_LEVEL  # healthy means HEALTHY and ACTIVE
        if level is StatusLevel.HEALTHY:
            self._healthy(now)
            return None
        self._healthy_since = None
        slot, fallback = self.fallbacks.resolve(level)
        if self.phase is Phase.VERIFY:
            self._failed(now, "unverified", f"{level.name} {self._ago(now)}" + (f": {detail}" if detail else ""))
        if self._slot is None:
            if self._held or self.phase is Phase.GAVE_UP:
                return None
            self._start(slot, level, now, detail)
        elif slot != self._slot:
            if self.phase is Phase.CHAIN:  # past the chain, a level change changes nothing
                self._escalate(f"level {level.name}: {slot}")
            self._slot = slot  # each level keeps its own place in the episode: a flapping level spends retries
        if now < self._not_before:
            return None
        if self.phase is Phase.CHAIN:
            index, _ = self._positions.setdefault(slot, [0, 0])
            if not can_act:  # its own fallback left it inactive (a shutdown): no chain action can run
                self._escalate(f"{detail or 'not active'}: no fallback action can run -> give-up")
                self.phase = Phase.GIVEUP
                self._publish("giving_up", "the component is not active")
            elif fallback is not None and index < len(fallback.action):
                return self._begin(fallback.action[index], now)
            else:
                self.phase = Phase.GIVEUP
                self._publish("giving_up", "every fallback action is spent")
        if self.phase is Phase.GIVEUP:
            giveup = self.fallbacks.on_giveup
            if giveup is not None and self._giveup[0] < len(giveup.action):
                return self._begin(giveup.action[self._giveup[0]], now)
            self.phase = Phase.GAVE_UP
            self._publish("gave_up", self.record.detail if self.record else "")
        return None

    def done(self, success: bool, now: float, *, outcome: str = "", detail: str = "") -> None:
        """Report the outcome of the action `due` returned (`outcome`: "raised", "timed_out" or
        "failed" when not `success`). A success is verified for ``verify_for`` before it re-arms."""
        if self.pending is None:
            raise InvalidState("FallbackChain.done() without an action out")
        action, self.pending = self.pending, None
        if self.phase is Phase.GIVEUP:
            self._end_giveup_attempt(success, now, outcome, detail)
            return
        if not success:
            self._failed(now, outcome or "failed", detail)
            return
        verify = self._verify_window()
        if verify <= 0:
            self._end("succeeded", now, detail)
            return
        self.phase, self._returned_at, self._verify_until = Phase.VERIFY, now, now + verify
        self._healthy_since = None
        self._attempt_outcome("verifying", now, detail)
        self._publish("verifying", f"{action.label} returned True: verifying for {verify:g} s")

    # --- internals --------------------------------------------------------------------------
    def _healthy(self, now: float) -> None:
        if self._healthy_since is None:
            self._healthy_since = now
        if now - self._healthy_since >= self.policy.stable_after:  # stable: the streak and the count are over
            self._held, self._streak = False, 0
            self._starts.clear()
        if self.phase is Phase.VERIFY:
            if now >= self._verify_until:
                self._end("verified", now, "")
        elif self._slot is not None and now - self._healthy_since >= self._verify_window():
            # healthy by itself: over once it held through the window too (a blip is no recovery)
            if self.phase is Phase.GAVE_UP or self._held:
                if self._held and self.phase is not Phase.GAVE_UP:  # healthy before its give-up actions ended
                    self._publish("gave_up", "intensity limit: held until healthy for stable_after")
                self._last_end = now
                self._forget()  # its record is closed: a new failure is a new episode
            else:
                self._end("", now, f"healthy again for {self._verify_window():g} s")

    def _start(self, slot: str, level: StatusLevel, now: float, detail: str) -> None:
        self.episode += 1
        near = self._last_end is not None and now - self._last_end < self.policy.stable_after
        self._streak = self._streak + 1 if near else 0
        window = self.policy.episode_window
        while self._starts and self._starts[0] <= now - window:
            self._starts.popleft()
        self._starts.append(now)
        self._forget()
        self._slot = slot
        self.record = EpisodeRecord(self.component, "fallbacks", self.episode, int(level),
                                    detail or level.name, now, self._wall())
        if len(self._starts) > self.policy.max_episodes:
            self._held = True
            self.phase = Phase.GIVEUP
            self._escalate(f"intensity limit: {len(self._starts)} episodes in {window:g} s "
                           f"(max_episodes {self.policy.max_episodes}): giving up")
            self._publish("giving_up", f"more than {self.policy.max_episodes} episodes in {window:g} s")
            return
        delay = self.policy.episode_backoff.delay(self._streak)
        self._not_before = now + delay
        self._publish("recovering", f"episode back-off {delay:g} s: episode {self._streak + 1} in a row, each "
                                    f"within stable_after {self.policy.stable_after:g} s" if delay else "")

    def _begin(self, action: Action, now: float) -> Action:
        self.pending = action
        if self.record is not None:
            self.record.begin(action.label, now)
            self._publish(self.record.state if self.phase is Phase.GIVEUP else "recovering")
        return action

    def _failed(self, now: float, outcome: str, detail: str) -> None:
        """The attempt out (or in its verification window) failed: it uses a retry, then backs off."""
        self._attempt_outcome(outcome, now, detail)
        self._back_off(now)
        self.phase = Phase.CHAIN
        fallback = getattr(self.fallbacks, self._slot) if self._slot is not None else None
        position = self._positions.setdefault(self._slot or "", [0, 0])
        position[1] += 1
        if fallback is not None and fallback.max_retries is not None and position[1] >= fallback.max_retries:
            spent = fallback.action[position[0]].label if position[0] < len(fallback.action) else "?"
            position[0], position[1] = position[0] + 1, 0
            following = (fallback.action[position[0]].label if position[0] < len(fallback.action)
                         else "give-up")
            self._escalate(f"{spent} x{fallback.max_retries} spent -> {following}")
        self._publish("recovering")

    def _end_giveup_attempt(self, success: bool, now: float, outcome: str, detail: str) -> None:
        """on_giveup honours max_retries: each action until it returns True, at most max_retries
        times (None: once; a give-up that never ends is none); then the next action."""
        self._attempt_outcome("succeeded" if success else (outcome or "failed"), now, detail)
        giveup = self.fallbacks.on_giveup
        retries = giveup.max_retries if giveup is not None and giveup.max_retries is not None else 1
        self._giveup[1] += 1
        if success or self._giveup[1] >= retries:
            self._giveup = [self._giveup[0] + 1, 0]
        if not success:
            self._back_off(now)
        self._publish("giving_up")

    def _end(self, outcome: str, now: float, detail: str) -> None:
        """The episode is over and recovered: re-arm."""
        if outcome:
            self._attempt_outcome(outcome, now, detail)
        self._publish("recovered", detail or "verified: healthy through the window")
        self._last_end = now
        self.record = None
        self._forget()

    def _ago(self, now: float) -> str:
        return f"{max(0.0, now - self._returned_at):.2f} s after it"

    def _back_off(self, now: float) -> None:
        """One more failed attempt in this episode: the next one waits backoff.delay(failures)."""
        self.failures += 1
        self._not_before = now + self.backoff.delay(self.failures)

    def _verify_window(self) -> float:
        fallback = getattr(self.fallbacks, self._slot) if self._slot is not None else None
        return self.policy.verify_for if fallback is None or fallback.verify_for is None else fallback.verify_for

    def _attempt_outcome(self, outcome: str, now: float, detail: str) -> None:
        if self.record is not None:
            self.record.end(outcome, now, detail)

    def _escalate(self, line: str) -> None:
        if self.record is not None:
            self.record.escalate(line)

    def _publish(self, state: str, detail: str = "") -> None:
        if self.record is None:
            return
        self.record.move(state, detail)
        if self._on_record is not None:
            self._on_record(self.record)


def bind_fallbacks(fallbacks: ComponentFallbacks, component: Any) -> ComponentFallbacks:
    """`fallbacks` with every unbound reference to `component`'s methods bound to it (after JSON)."""

    def bound(fb: Fallback | None) -> Fallback | None:
        if fb is None:
            return None
        actions = [a.bind(component) if a.kind is ActionKind.COMPONENT and a.method is None
                   and a.component == component.component_name else a for a in fb.action]
        return attrs.evolve(fb, action=actions)

    return ComponentFallbacks(**{slot: bound(getattr(fallbacks, slot)) for slot in _SLOTS})
