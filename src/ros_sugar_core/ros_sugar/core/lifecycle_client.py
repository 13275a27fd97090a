"""`LifecycleClient`: a remote lifecycle node's get_state and change_state, with deadlines.

Used by the Launcher (readiness, bring-up, wind-down) and by the built-in lifecycle actions on a
component in another process (`ros_sugar.actions`). The calls go through `service_call`; what is
lifecycle-specific is here:

- Readiness is a `get_state` that gets an answer (a query, sent again until then): a node's services
  are in the graph before its process answers, and after a kill -9 the graph is wrong for ~20 s.
- A change_state unanswered for `_ANSWER_ATTEMPT` looks at the node's state: once it is the
  transition's goal, the change is done (its answer was lost after the request was served, which a
  fresh client can meet on its first call).
- Every wait ends as soon as `alive()` says the process it is for has exited, or `interrupted()` says
  a shutdown was asked.
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from lifecycle_msgs.srv import ChangeState, GetState

from .service_call import call_once, call_until_answered, silence, wait_answer

__all__ = ["GOALS", "LifecycleClient"]

_Alive = Callable[[], bool]

_PROBE_ATTEMPT = 0.5  # seconds one get_state probe waits for an answer before it is sent again
_ANSWER_ATTEMPT = 1.0  # seconds a change_state waits for its answer before it looks at the state
GOALS = {"configure": "inactive", "activate": "active", "deactivate": "inactive", "cleanup": "unconfigured",
         "shutdown": "finalized"}  # the state each transition ends in when it succeeds


def _yes() -> bool:
    return True


class LifecycleClient:
    """get_state / change_state of the lifecycle node `name` (``/ns/name``, or relative to `node`'s
    namespace), through `node`, which spins elsewhere."""

    def __init__(self, node: Any, name: str, interrupted: Callable[[], bool] = lambda: False) -> None:
        self.name = name
        self._node = node
        self._interrupted = interrupted  # a shutdown was asked: every wait ends at once, as a failure
        self._get = node.create_client(GetState, f"{name}/get_state")
        self._change = node.create_client(ChangeState, f"{name}/change_state")

    def silence(self, timeout: float) -> str:
        """Why get_state got no answer within `timeout` seconds, naming the service."""
        return silence(self._get, timeout)

    def destroy(self) -> None:
        self._node.destroy_client(self._get)
        self._node.destroy_client(self._change)

    def _stop(self, alive: _Alive) -> Callable[[], bool]:
        return lambda: self._interrupted() or not alive()

    def wait_ready(self, deadline: float, alive: _Alive = _yes) -> bool:
        """True once the node answers get_state; False at `deadline`, or as soon as `alive()` is False."""
        return call_until_answered(self._get, GetState.Request(), deadline, attempt=_PROBE_ATTEMPT,
                                   stop=self._stop(alive)) is not None

    def state(self, deadline: float, alive: _Alive = _yes) -> str | None:
        """The node's lifecycle state label (``active``...), None without an answer by `deadline`."""
        response = call_once(self._get, GetState.Request(), deadline, graph_wait=0.0, stop=self._stop(alive))
        return None if response is None else str(response.current_state.label)

    def change(self, label: str, deadline: float, alive: _Alive = _yes) -> bool | None:
        """Request the transition `label` (configure, activate, deactivate, shutdown...): True on success, or
        when its answer is late and the node is in the transition's goal state (the answer was lost); False
        if refused; None without an answer by `deadline`."""
        request = ChangeState.Request()
        request.transition.label = label
        goal = GOALS.get(label)
        stop = self._stop(alive)
        future = self._change.call_async(request)
        try:
            while True:
                if wait_answer(future, min(deadline, time.monotonic() + _ANSWER_ATTEMPT), stop):
                    return bool(future.result().success)
                if time.monotonic() >= deadline or stop():
                    return None
                if goal is not None and self.state(min(deadline, time.monotonic() + _PROBE_ATTEMPT), alive) == goal:
                    return True  # served, and its answer lost
        finally:
            if not future.done():
                self._change.remove_pending_request(future)

    def bring_to(self, target: str, deadline: float, alive: _Alive = _yes) -> bool:
        """Configure and/or activate until the node is `target` (``inactive`` or ``active``); False at
        `deadline`, on a refused transition, or as soon as `alive()` is False (its process exited)."""
        steps = {"unconfigured": "configure", "inactive": "activate"}
        while True:
            state = self.state(deadline, alive)
            if state is None:
                return False
            if state == target:
                return True
            label = steps.get(state)
            if label is None or (target == "inactive" and state == "inactive"):
                return False
            if not self.change(label, deadline, alive):
                return False

    def deactivate(self, deadline: float) -> bool:
        """INACTIVE: deactivated if active; False if it ends anywhere else."""
        state = self.state(deadline)
        if state == "active":
            return bool(self.change("deactivate", deadline))
        return state == "inactive"

    def restart(self, deadline: float) -> bool:
        """Deactivate (if active), clean up, configure and activate: ACTIVE again from a fresh configure."""
        return (self.deactivate(deadline) and bool(self.change("cleanup", deadline))
                and self.bring_to("active", deadline))

    def shut_down(self, deadline: float, *, deactivate_first: bool = True) -> bool:
        """The shutdown transition from whichever primary state the node is in (an active one deactivated first,
        unless not `deactivate_first`: the lifecycle allows shutdown from ACTIVE); True once FINALIZED."""
        state = self.state(deadline)
        if state == "finalized":
            return True
        if state is None or (state == "active" and deactivate_first and not self.change("deactivate", deadline)):
            return False
        return bool(self.change("shutdown", deadline))  # success: FINALIZED (a finalized process may exit at once)
