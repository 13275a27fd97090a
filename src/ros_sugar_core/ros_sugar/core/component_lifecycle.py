"""`LifecycleMachinery`: how a `BaseComponent` takes its lifecycle transitions, whoever asks for them.

- **Serialized.** Every transition, local (`drive_lifecycle`, ``trigger_*``) or over the
  ``change_state`` service, holds the transition lock: a second caller waits for the first and
  then sees the state it left.
- **Off the executor.** rclpy runs ``change_state`` on the executor thread and raises on a
  transition invalid in the current state, leaving the caller without an answer; here each request
  runs on the lifecycle runner and is answered ``success=False`` on any error.
- **Reported.** rclpy turns an exception in a transition callback into ERROR silently: the reason is
  logged and kept (`last_transition_error`).
- **Outputs are lifecycle publishers**, silent from the start of a deactivate until ACTIVE again.
- **A late fallback thread cannot act** (`_late_fallback_thread`, given by `FallbackDriver`): a
  transition asked from the thread of a fallback attempt that is over fails at once.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.task import Future

from .._shown import shown
from ..errors import InvalidAction
from .action_runner import ActionRunner, Job, RunnerFull, Status

__all__ = ["LIFECYCLE_VERBS", "LifecycleMachinery"]

LIFECYCLE_VERBS = ("start", "stop", "restart", "shutdown")
_TRANSITION_CALLBACKS = ("configure", "cleanup", "shutdown", "activate", "deactivate", "error")


class LifecycleMachinery(LifecycleNode):
    """The lifecycle part of `BaseComponent` (see the module docstring); its state is made by `init_node`."""

    component_name: str
    last_transition_error: str
    publishers_dict: dict[str, Any]
    _alive: bool
    _transition_lock: threading.RLock
    _transition_started: tuple[str, float] | None
    _lifecycle_runner: ActionRunner
    _reentrant: Any

    def _late_fallback_thread(self) -> bool:
        """True on the thread of a fallback attempt that is over (`FallbackDriver`)."""
        return False

    def _transition_over(self) -> None:
        """A transition callback returned (a hung one that came back ends its report: `BaseComponent`)."""

    @property
    def lifecycle_state(self) -> str:
        """``unconfigured``, ``inactive``, ``active`` or ``finalized`` (or a transition's label)."""
        return str(self._state_machine.current_state[1])

    def _wrap_transition_callbacks(self) -> None:
        """rclpy turns an exception in a transition callback into ERROR silently: log it and keep the reason.
        A transition asked, by any way (``trigger_*`` too), from the thread of a fallback attempt that is over
        fails at once: the late thread of a timed-out attempt cannot stop or restart the component under the
        attempt that replaced it, nor cancel that one's episode."""
        for transition in _TRANSITION_CALLBACKS:
            state_id = next(k for k, cb in self._callbacks.items() if cb.__name__ == f"on_{transition}")
            self._callbacks[state_id] = self._reported(transition, self._callbacks[state_id])

    def _reported(self, transition: str, callback: Callable[[LifecycleState], TransitionCallbackReturn]
                  ) -> Callable[[LifecycleState], TransitionCallbackReturn]:
        def run(state: LifecycleState) -> TransitionCallbackReturn:
            if self._late_fallback_thread():  # a late thread of a fallback attempt that is over
                self.last_transition_error = (f"{transition} asked by a fallback attempt that is over (it timed "
                                              "out, or the component was stopped since)")
                self.get_logger().warning(f"component '{self.component_name}': {self.last_transition_error}: "
                                          "refused")
                return TransitionCallbackReturn.FAILURE
            if transition != "configure" and transition != "activate":
                self._enable_outputs(False, state)  # silent from the start of a deactivate (cleanup, shutdown)
            self._transition_started = (transition, time.monotonic())
            try:
                result = callback(state)
            except Exception as exc:
                self.last_transition_error = f"on_{transition} raised {type(exc).__name__}: {shown(exc, str)}"
                result = TransitionCallbackReturn.ERROR
            else:
                if result != TransitionCallbackReturn.SUCCESS:
                    self.last_transition_error = f"on_{transition} returned {getattr(result, 'name', result)}"
            finally:
                self._transition_started = None
                self._transition_over()
            if (result == TransitionCallbackReturn.SUCCESS and transition == "activate") \
                    or (result != TransitionCallbackReturn.SUCCESS and state.label == "active"):
                self._enable_outputs(True, state)  # ACTIVE (again: a deactivate that failed), whatever on_* call
            if result != TransitionCallbackReturn.SUCCESS:
                self.get_logger().error(f"component '{self.component_name}': transition '{transition}' from "
                                        f"{state.label}: {self.last_transition_error}")
            return result

        return run

    def _enable_outputs(self, enabled: bool, state: LifecycleState) -> None:
        for pub in self.publishers_dict.values():
            (pub.on_activate if enabled else pub.on_deactivate)(state)

    def _serve_change_state_off_the_executor(self) -> None:
        """rclpy runs ChangeState on the executor thread and raises on a transition invalid in the
        current state (leaving the caller without an answer). Run each request on the lifecycle
        runner, serialized with local transitions, and answer success=False on any error."""
        service = self._service_change_state
        handler = service.callback
        service.callback_group = self._reentrant
        self._reentrant.add_entity(service)

        def transition(request: Any, response: Any) -> Any:
            with self._transition_lock:
                return handler(request, response)

        async def serve(request: Any, response: Any) -> Any:
            label = request.transition.label or str(request.transition.id)
            try:
                job = self._lifecycle_runner.submit(lambda: transition(request, response),
                                                    label=f"transition {label}", timeout=math.inf)
            except RunnerFull as exc:
                self.get_logger().error(f"component '{self.component_name}': {exc}")
                response.success = False
                return response
            await self._awaited(job)
            if job.status is not Status.SUCCEEDED:
                self.get_logger().error(f"component '{self.component_name}': {job.describe()} refused in state "
                                        f"{self.lifecycle_state}")
                response.success = False
            return response

        service.callback = serve  # type: ignore[assignment]  # rclpy awaits coroutine callbacks

    async def _awaited(self, job: Job) -> None:
        """Wait for `job` in a coroutine callback, leaving the executor free meanwhile."""
        future = Future()
        executor = self.executor

        def told(_job: Job) -> None:
            future.set_result(None)
            if executor is not None:
                executor.wake()

        job.add_done_callback(told)
        await future

    def _transition(self, name: str) -> bool:
        try:
            result = getattr(self, f"trigger_{name}")()
        except Exception as exc:
            self.last_transition_error = f"{name} is not possible from {self.lifecycle_state} ({exc})"
            self.get_logger().error(f"component '{self.component_name}': {self.last_transition_error}")
            return False
        return bool(result == TransitionCallbackReturn.SUCCESS)

    def drive_lifecycle(self, verb: str) -> bool:
        """Take the lifecycle to where `verb` (start, stop, restart, shutdown) says; True once there.

        What the built-in lifecycle actions call, whatever methods a subclass defines under
        those names. Serialized with every other transition: a second caller waits for the
        first and then sees the state it left.
        """
        if verb not in LIFECYCLE_VERBS:
            raise InvalidAction(f"component '{self.component_name}': unknown lifecycle verb {verb!r}; "
                             f"expected one of {', '.join(LIFECYCLE_VERBS)}")
        with self._transition_lock:
            if not self._alive:
                self.last_transition_error = "the node is destroyed"
                return False
            if self._late_fallback_thread():
                self.last_transition_error = ("the fallback attempt asking is over (it timed out, or the "
                                              "component was stopped since)")
                self.get_logger().warning(f"component '{self.component_name}': {verb} refused: "
                                          f"{self.last_transition_error}")
                return False
            self.last_transition_error = ""
            if verb != "shutdown" and self.lifecycle_state == "finalized":
                self.last_transition_error = (f"{verb} is not possible: component '{self.component_name}' is "
                                              "finalized (shut down); only a new process can start it again "
                                              "(respawn)")
                self.get_logger().error(self.last_transition_error)
                return False
            if verb == "start":
                ok = self._start()
            elif verb == "stop":
                ok = self._stop()
            elif verb == "restart":
                ok = self._stop() and self._transition("cleanup") and self._start()
            else:
                ok = self.lifecycle_state == "finalized" or self._transition("shutdown")
                ok = ok and self.lifecycle_state == "finalized"
        return ok

    def _start(self) -> bool:
        if self.lifecycle_state == "unconfigured" and not self._transition("configure"):
            return False
        if self.lifecycle_state == "inactive" and not self._transition("activate"):
            return False
        return self.lifecycle_state == "active"

    def _stop(self) -> bool:
        if self.lifecycle_state == "active" and not self._transition("deactivate"):
            return False
        return self.lifecycle_state == "inactive"

    def trigger_configure(self) -> Any:
        with self._transition_lock:
            return super().trigger_configure()

    def trigger_cleanup(self) -> Any:
        with self._transition_lock:
            return super().trigger_cleanup()

    def trigger_activate(self) -> Any:
        with self._transition_lock:
            return super().trigger_activate()

    def trigger_deactivate(self) -> Any:
        with self._transition_lock:
            return super().trigger_deactivate()

    def trigger_shutdown(self) -> Any:
        with self._transition_lock:
            return super().trigger_shutdown()
