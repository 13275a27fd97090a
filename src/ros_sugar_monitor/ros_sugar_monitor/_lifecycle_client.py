"""The Launcher's side of a remote lifecycle node: readiness, get_state and change_state with deadlines.

A node's services are "ready" in the graph before its process answers, and after a kill -9
the dead process's endpoints linger in discovery for a while: rmw_fastrtps then says "not
available" as long as the graph counts a dead server's request reader and reply writer unevenly
(until its lease ends, ~20 s), even when the live server has matched. So readiness is a
`get_state` that gets an answer, sent again every `_PROBE_ATTEMPT` until the deadline, with no
graph look-up first.
An answer can also be lost after the request was served: rmw_fastrtps drops a reply to a client
whose reply reader the server has not matched yet ("failed to send response (timeout)"), which
a fresh client can meet on its first call. So a change_state unanswered for `_ANSWER_ATTEMPT`
looks at the node's state: once it is the transition's goal, the change is done.
Calls wait on their future's done callback (the launcher's node spins on an executor thread
of its own): no executor per call. Every wait also ends as soon as `alive()` says the process
it is for has exited (a crash during the bring-up is seen at once, not at the deadline).
"""

# mypy: disallow-untyped-calls=False

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.node import Node

_Alive = Callable[[], bool]

_PROBE_ATTEMPT = 0.5  # seconds one get_state probe waits for an answer before it is sent again
_GRAPH_POLL = 0.01  # seconds between looks at the answer and at the graph during a probe
_ANSWER_ATTEMPT = 1.0  # seconds a change_state waits for its answer before it looks at the state
_GOALS = {"configure": "inactive", "activate": "active", "deactivate": "inactive", "cleanup": "unconfigured",
          "shutdown": "finalized"}  # the state each transition ends in when it succeeds


class LifecycleClient:
    """get_state / change_state of the lifecycle node `fqn` (``/ns/name``), through `node`."""

    def __init__(self, node: Node, fqn: str, interrupted: Callable[[], bool] = lambda: False) -> None:
        self.fqn = fqn
        self._node = node
        self._interrupted = interrupted  # a shutdown was asked: every wait ends at once, as a failure
        self._get = node.create_client(GetState, f"{fqn}/get_state")
        self._change = node.create_client(ChangeState, f"{fqn}/change_state")

    def destroy(self) -> None:
        self._node.destroy_client(self._get)
        self._node.destroy_client(self._change)

    def _call(self, client: Any, request: Any, deadline: float, alive: _Alive) -> Any:
        """The answer by `deadline`, else None (the request is then dropped)."""
        future = client.call_async(request)
        response = self._answer(future, deadline, alive)
        if response is None:
            client.remove_pending_request(future)
        return response

    def _answer(self, future: Any, until: float, alive: _Alive) -> Any:
        """`future`'s answer once it is in; None at `until`, or at once on a shutdown or an exit."""
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        while not done.wait(min(_GRAPH_POLL * 5, max(0.0, until - time.monotonic()))):
            if time.monotonic() >= until or self._interrupted() or not alive():
                return None
        return future.result()

    def wait_ready(self, deadline: float, alive: Callable[[], bool]) -> bool:
        """True once the node answers get_state; False at `deadline`, or as soon as `alive()` is False.
        A probe is sent again after `_PROBE_ATTEMPT`, or at once when the graph starts to show the service
        (the probe sent before went nowhere)."""
        while alive() and time.monotonic() < deadline and not self._interrupted():
            seen = self._get.service_is_ready()
            future = self._get.call_async(GetState.Request())
            attempt_end = min(deadline, time.monotonic() + _PROBE_ATTEMPT)
            while not future.done() and time.monotonic() < attempt_end and alive() and not self._interrupted():
                if not seen and self._get.service_is_ready():
                    break
                time.sleep(_GRAPH_POLL)
            if future.done():
                return True
            self._get.remove_pending_request(future)
        return False

    def state(self, deadline: float, alive: _Alive = lambda: True) -> str | None:
        """The node's lifecycle state label (``active``...), None without an answer by `deadline`."""
        response = self._call(self._get, GetState.Request(), deadline, alive)
        return None if response is None else str(response.current_state.label)

    def change(self, label: str, deadline: float, alive: _Alive = lambda: True) -> bool:
        """Request the transition `label` (configure, activate, deactivate, shutdown...); True on success, or
        when its answer is late and the node is in the transition's goal state (the answer was lost)."""
        request = ChangeState.Request()
        request.transition.label = label
        goal = _GOALS.get(label)
        future = self._change.call_async(request)
        try:
            while True:
                response = self._answer(future, min(deadline, time.monotonic() + _ANSWER_ATTEMPT), alive)
                if response is not None:
                    return bool(response.success)
                if time.monotonic() >= deadline or self._interrupted() or not alive():
                    return False
                if goal is not None and self.state(min(deadline, time.monotonic() + _PROBE_ATTEMPT), alive) == goal:
                    return True  # served, and its answer lost
        finally:
            if not future.done():
                self._change.remove_pending_request(future)

    def bring_to(self, target: str, deadline: float, alive: _Alive = lambda: True) -> bool:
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

    def wind_down(self, deadline: float) -> bool:
        """Deactivate if active, then the shutdown transition; True once finalized."""
        state = self.state(deadline)
        if state == "active" and not self.change("deactivate", deadline):
            return False
        if state in ("active", "inactive", "unconfigured"):
            return self.change("shutdown", deadline)
        return state == "finalized"
