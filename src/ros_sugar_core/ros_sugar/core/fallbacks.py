"""Fallbacks: how a component recovers, and `FallbackChain`, the pure state of a recovery.

Resolution (the seed's, with its gaps fixed):

1. A failure at a level uses that level's fallback (``on_algorithm_fail``,
   ``on_component_fail``, ``on_system_fail``); a level without one, and a general
   failure, use ``on_any_fail``.
2. The fallback's actions run in order; each one up to ``max_retries`` times (``None``:
   forever, so later actions are never reached), a failed attempt being one that does not
   return True.
3. When every action is spent, the chain gives up: ``on_giveup``'s actions run once each,
   then nothing runs until the component is healthy again.
4. An attempt that returns True ends the episode: the component is set HEALTHY and the chain
   re-arms, so the next failure starts again from step 1. Becoming healthy any other way
   re-arms it too, once no action is out: at most one fallback action runs at a time, even
   when the health flaps while one runs.
5. Attempts after a failed one wait a back-off (`Backoff`: exponential, capped) instead of
   firing at tick rate. A change of failure level mid-episode starts that level's fallback.
"""

from __future__ import annotations

import enum
from collections.abc import Collection
from typing import Any

import attrs

from .. import _json as J
from .._shown import shown
from ..errors import InvalidAction, InvalidState, SerializationError
from .action import Action, allowlist
from .config import Backoff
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


@attrs.frozen
class Fallback:
    """``Fallback(action | [actions], max_retries=None)``: actions tried in order, each up to max_retries times."""

    action: tuple[Action, ...] = attrs.field(converter=_actions)
    max_retries: int | None = attrs.field(default=None, validator=_retries)

    def to_dict(self) -> dict[str, Any]:
        """Schema ``ros_sugar/fallback``: the actions in order and max_retries (null: forever)."""
        return {"schema": FALLBACK_SCHEMA, "version": VERSION, "action": [a.to_dict() for a in self.action],
                "max_retries": self.max_retries}

    @classmethod
    def from_dict(cls, data: Any, *, allowed_functions: Collection[str] = (), where: str = "fallback") -> Fallback:
        allowlist(allowed_functions)  # a bad allowlist fails even where no function is named
        data = J.record(data, where, (*J.HEADER, "action", "max_retries"))
        J.schema(data, FALLBACK_SCHEMA, VERSION, where)
        actions = [Action.from_dict(a, allowed_functions=allowed_functions, where=f"{where}.action[{i}]")
                   for i, a in enumerate(J.field(data, "action", list, where))]
        try:
            return cls(actions, max_retries=J.field(data, "max_retries", (int, type(None)), where, None))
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
    CHAIN = "chain"
    GIVEUP = "giveup"
    GAVE_UP = "gave_up"


class FallbackChain:
    """Which fallback action to run, and when, for one component. Pure: time is passed in.

    Call `due(level, now)` on every tick; run the Action it returns (if any) and report the
    outcome with `done(success, now)`. While an action is out, `due` returns None.
    """

    def __init__(self, fallbacks: ComponentFallbacks, backoff: Backoff | None = None) -> None:
        self.fallbacks = fallbacks
        self.backoff = backoff or Backoff()
        self.rearm()

    def rearm(self) -> None:
        """Forget the episode: the next failure starts from the top of its fallback."""
        self._slot: str | None = None
        self.phase = Phase.CHAIN
        self._index = 0
        self._attempts = 0
        self._giveup_index = 0
        self.failures = 0
        self._not_before = float("-inf")
        self.pending: Action | None = None

    @property
    def gave_up(self) -> bool:
        return self.phase is Phase.GAVE_UP

    def due(self, level: StatusLevel, now: float) -> Action | None:
        """The action to run now for a failure at `level`; None when healthy, waiting or done."""
        if self.pending is not None:
            return None
        if level is StatusLevel.HEALTHY:
            if self._slot is not None or self.phase is not Phase.CHAIN:
                self.rearm()
            return None
        slot, fallback = self.fallbacks.resolve(level)
        if slot != self._slot:
            waited = self._not_before
            self.rearm()
            self._slot, self._not_before = slot, waited  # a level change does not skip a back-off
        if now < self._not_before:
            return None
        if self.phase is Phase.CHAIN:
            if fallback is not None and self._index < len(fallback.action):
                self.pending = fallback.action[self._index]
                return self.pending
            self.phase = Phase.GIVEUP
        if self.phase is Phase.GIVEUP:
            giveup = self.fallbacks.on_giveup
            if giveup is not None and self._giveup_index < len(giveup.action):
                self.pending = giveup.action[self._giveup_index]
                self._giveup_index += 1
                return self.pending
            self.phase = Phase.GAVE_UP
        return None

    def done(self, success: bool, now: float) -> None:
        """Report the outcome of the action `due` returned. Success re-arms the chain."""
        if self.pending is None:
            raise InvalidState("FallbackChain.done() without an action out")
        self.pending = None
        if success:
            self.rearm()
            return
        self.failures += 1
        self._not_before = now + self.backoff.delay(self.failures)
        if self.phase is Phase.CHAIN:
            self._attempts += 1
            fallback = getattr(self.fallbacks, self._slot) if self._slot is not None else None
            if fallback is not None and fallback.max_retries is not None and self._attempts >= fallback.max_retries:
                self._index += 1
                self._attempts = 0


def bind_fallbacks(fallbacks: ComponentFallbacks, component: Any) -> ComponentFallbacks:
    """`fallbacks` with every unbound reference to `component`'s methods bound to it (after JSON)."""

    def bound(fb: Fallback | None) -> Fallback | None:
        if fb is None:
            return None
        actions = [a.bind(component) if a.kind == "component" and a.method is None
                   and a.component == component.component_name else a for a in fb.action]
        return Fallback(actions, max_retries=fb.max_retries)

    return ComponentFallbacks(**{slot: bound(getattr(fallbacks, slot)) for slot in _SLOTS})
