"""`FallbackDriver`: a `BaseComponent`'s own fallbacks, how they are set and how they run.

The setters (`on_fail`, `on_component_fail`, ... and the `fallbacks` property) build the
`ComponentFallbacks` description; once the node exists, the fallback timer asks the
`FallbackChain` (`ros_sugar.core.fallbacks`: which action is due, with its back-off, its
verification and its escalation) and runs the action on the fallback runner, one at a time, with a
deadline. Fallbacks run only while ACTIVE. An attempt is numbered: a cancelled or timed-out
attempt's late answer is ignored, and the lifecycle requests of its thread are refused
(`_late_fallback_thread`); a deactivate, cleanup or shutdown that is not one of its own actions
cancels the recovery in progress.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import attrs

from .._shown import shown
from ..errors import InvalidAction, InvalidConfig
from .action import Action, ActionContext
from .action_runner import ActionRunner, Job, RunnerFull, Status
from .component_lifecycle import LifecycleMachinery
from .config import BaseComponentConfig
from .fallbacks import ComponentFallbacks, Fallback, FallbackChain
from .status import HealthStatus, StatusLevel

__all__ = ["FallbackDriver"]

_log = logging.getLogger("ros_sugar.core.base_component")
_SETTERS = {"on_any_fail": "on_fail", "on_system_fail": "on_system_fail", "on_component_fail": "on_component_fail",
            "on_algorithm_fail": "on_algorithm_fail", "on_giveup": "on_giveup"}  # fallbacks slot -> its setter
_JOB_OUTCOMES = {Status.RAISED: "raised", Status.TIMEOUT: "timed_out"}  # a fallback attempt's, in its record


class FallbackDriver(LifecycleMachinery):
    """The fallback part of `BaseComponent` (see the module docstring); its state is made by `init_node`."""

    config: BaseComponentConfig
    health_status: HealthStatus
    action_context: ActionContext
    broadcast_status: Callable[[], None]
    _node_started: bool
    _fallbacks: ComponentFallbacks
    _chain: FallbackChain
    _chain_lock: threading.Lock
    _attempt: int
    _in_fallback: threading.local
    _fallback_runner: ActionRunner

    def _late_fallback_thread(self) -> bool:
        attempt = self._fallback_attempt()
        return attempt is not None and attempt != self._attempt

    # --- setting them ---------------------------------------------------------------------------
    def _with_default(self, fallbacks: ComponentFallbacks | None) -> ComponentFallbacks:
        if fallbacks is not None and not isinstance(fallbacks, ComponentFallbacks):
            raise InvalidConfig(f"component '{self.component_name}': fallbacks must be ComponentFallbacks, "
                                f"got {type(fallbacks).__name__}")
        fallbacks = fallbacks or ComponentFallbacks()
        if fallbacks.on_any_fail is None:  # Sugarcoat's default: keep broadcasting the failure
            fallbacks = attrs.evolve(fallbacks, on_any_fail=Fallback(Action(self.broadcast_status), max_retries=None))
        return fallbacks

    @property
    def fallbacks(self) -> ComponentFallbacks:
        return self._fallbacks

    @fallbacks.setter
    def fallbacks(self, value: ComponentFallbacks | None) -> None:
        if self._node_started:
            raise InvalidConfig(f"component '{self.component_name}': fallbacks are read-only once the node started")
        self._fallbacks = self._with_default(value)

    def _set_fallback(self, slot: str, action: Action | list[Action] | None, max_retries: int | None,
                      fallback: Action | list[Action] | None = None) -> None:
        if fallback is not None:  # the spelling of Sugarcoat's downstream docs
            if action is not None:
                raise InvalidAction(f"component '{self.component_name}': {slot}: give action= or fallback=, not both")
            _log.warning("component '%s': %s(fallback=...) is Sugarcoat's spelling; Sugar's is %s(action=...) "
                         "(accepted)", self.component_name, _SETTERS[slot], _SETTERS[slot])
            action = fallback
        if action is None:
            raise InvalidAction(f"component '{self.component_name}': {_SETTERS[slot]}() needs an action")
        try:
            fallback_ = Fallback(action, max_retries=max_retries)
        except InvalidAction as exc:
            raise InvalidAction(f"component '{self.component_name}': {slot}: {exc}") from exc
        self.fallbacks = attrs.evolve(self._fallbacks, **{slot: fallback_})

    def on_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                fallback: Action | list[Action] | None = None) -> None:
        """Sugarcoat's setter of ``fallbacks.on_any_fail`` (the fallback of any failure level without its own).
        ``fallback=`` is accepted for ``action=`` (the spelling of Sugarcoat's downstream docs), with a warning."""
        self._set_fallback("on_any_fail", action, max_retries, fallback)

    def on_system_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                       fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_system_fail`` (``fallback=``: as for `on_fail`)."""
        self._set_fallback("on_system_fail", action, max_retries, fallback)

    def on_component_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                          fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_component_fail`` (``fallback=``: as for `on_fail`)."""
        self._set_fallback("on_component_fail", action, max_retries, fallback)

    def on_algorithm_fail(self, action: Action | list[Action] | None = None, max_retries: int | None = None, *,
                          fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_algorithm_fail`` (``fallback=``: as for `on_fail`)."""
        self._set_fallback("on_algorithm_fail", action, max_retries, fallback)

    def on_giveup(self, action: Action | list[Action] | None = None, max_retries: int | None = 1, *,
                  fallback: Action | list[Action] | None = None) -> None:
        """Set ``fallbacks.on_giveup``: what runs once every fallback of a failure is exhausted."""
        self._set_fallback("on_giveup", action, max_retries, fallback)

    # --- fallback chain --------------------------------------------------------------------------
    def _fallback_tick(self) -> None:
        with self._chain_lock:
            state = self.lifecycle_state
            active = state == "active"
            if not active and (self._chain.record is None or self._chain.record.closed):
                return  # a stopped component stays stopped: no recovery runs
            health = self.health_status.snapshot
            level, detail = health.level, health.msg
            if not active and level is StatusLevel.HEALTHY:  # left inactive by its own fallback action
                level, detail = StatusLevel.FAILURE_COMPONENT_LEVEL, f"{state}, not active"
            action = self._chain.due(level, time.monotonic(), detail=detail, can_act=active)
            if action is None:
                return
            self._attempt += 1
            attempt = self._attempt
        self.get_logger().info(f"component '{self.component_name}': {self.health_status.level.name}, "
                               f"running fallback '{action.label}'")
        try:
            job = self._fallback_runner.submit(lambda: self._run_fallback(action, attempt),
                                               label=f"fallback {action.label}", timeout=self.config.action_timeout)
        except RunnerFull as exc:
            self.get_logger().error(f"component '{self.component_name}': {exc}")
            self._fallback_done(attempt, False)
            return
        job.add_done_callback(lambda done: self._fallback_done(attempt, done.status is Status.SUCCEEDED
                                                               and done.value is True, done))

    def _run_fallback(self, action: Action, attempt: int) -> Any:
        with self._chain_lock:
            if attempt != self._attempt:
                return False  # cancelled between the tick and this thread (an outside stop): not run
        self._in_fallback.attempt = attempt
        try:
            return action.execute(self.action_context)
        finally:
            self._in_fallback.attempt = None

    def _fallback_attempt(self) -> int | None:
        """The fallback attempt this thread is running, if it runs one."""
        return getattr(self._in_fallback, "attempt", None)

    def _fallback_done(self, attempt: int, recovered: bool, job: Job | None = None) -> None:
        if job is not None and job.status is Status.RAISED:
            self.get_logger().error(f"component '{self.component_name}': fallback {job.describe()}")
        with self._chain_lock:
            if attempt != self._attempt:
                return  # cancelled meanwhile (the component was stopped): the answer is moot
            if job is not None and job.status is Status.TIMEOUT:
                self._attempt += 1  # over: what its thread does if it ever returns (a restart...) is refused
            if recovered:
                self.health_status.set_healthy()
            if recovered:
                outcome, detail = "", ""
            elif job is None:
                outcome, detail = "failed", "the fallback runner was busy"
            elif job.status is Status.SUCCEEDED:
                outcome, detail = "failed", f"returned {shown(job.value)}"
            else:
                outcome, detail = _JOB_OUTCOMES.get(job.status, "failed"), job.describe()
            self._chain.done(recovered, time.monotonic(), outcome=outcome, detail=detail)

    def _cancel_recovery(self) -> None:
        """Forget the recovery in progress, unless this transition is one of its own actions."""
        if self._fallback_attempt() == self._attempt:
            return
        with self._chain_lock:
            self._attempt += 1
            self._chain.rearm(time.monotonic())
