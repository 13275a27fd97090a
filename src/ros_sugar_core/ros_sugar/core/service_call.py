"""Service calls with deadlines from a node that spins elsewhere: the one place that knows how they fail.

Every caller in Sugar (the built-in actions, the Monitor's routes, the Launcher's lifecycle client, the
examples' probe, the test helpers) goes through these two functions, so what rmw_fastrtps does to a
call is handled once:

- The graph's word that a service is there can be wrong for a while: after a kill -9 the dead server's
  endpoints linger until their lease ends (~20 s), counted unevenly, and the graph says "not available"
  while the live server has matched and would answer. So the graph is never a gate: `call_once` waits
  for it at most `graph_wait`, then sends anyway.
- A request can go nowhere when it is sent before the server is matched. `call_until_answered` (for
  queries, which are safe to send twice) sends it again every `attempt` seconds, or at once when the
  graph starts to show the service.
- An answer can be lost after the request was served (a reply to a client whose reply reader the
  server has not matched yet). Only the caller knows whether that can be checked (a lifecycle
  transition can: `LifecycleClient`), so a call here only reports "no answer".

A wait is on the future's done callback (no executor per call), and ends early when `stop()` says so
(a shutdown asked, the process the call is for has exited). An unanswered request is removed from the
client, so that a late answer is dropped instead of kept.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["GRAPH_POLL", "call_once", "call_until_answered", "silence", "wait_answer"]

GRAPH_POLL = 0.05  # seconds between looks at `stop()` (and at the graph, when a retry waits for it)
_SEEN_POLL = 0.01  # seconds between looks at the graph while a query waits for its answer
_Stop = Callable[[], bool]


def _never() -> bool:
    return False


def wait_answer(future: Any, until: float, stop: _Stop = _never) -> bool:
    """True once `future` is done; False at `until` (monotonic), or as soon as `stop()` is True."""
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    while not done.wait(min(GRAPH_POLL, max(0.0, until - time.monotonic()))):
        if time.monotonic() >= until or stop():
            return False
    return True


def call_once(client: Any, request: Any, deadline: float, *, graph_wait: float | None = None,
              stop: _Stop = _never) -> Any:
    """Send `request` once and return the answer by `deadline`, or None (the request is then removed).
    First the graph is given `graph_wait` seconds (None: half the time left) to show the service."""
    left = deadline - time.monotonic()
    wait = left / 2 if graph_wait is None else min(graph_wait, left)
    if wait > 0 and not client.service_is_ready():
        client.wait_for_service(timeout_sec=wait)
    future = client.call_async(request)
    if wait_answer(future, deadline, stop):
        return future.result()
    client.remove_pending_request(future)
    return None


def call_until_answered(client: Any, request: Any, deadline: float, *, attempt: float,
                        stop: _Stop = _never) -> Any:
    """A query: send `request`, again every `attempt` seconds or as soon as the graph starts to show the
    service (the request before went nowhere), until an answer comes; None at `deadline` or on `stop()`."""
    while time.monotonic() < deadline and not stop():
        seen = client.service_is_ready()
        future = client.call_async(request)
        done = threading.Event()
        future.add_done_callback(lambda _f, done=done: done.set())
        attempt_end = min(deadline, time.monotonic() + attempt)
        while not done.wait(_SEEN_POLL) and time.monotonic() < attempt_end and not stop():
            if not seen and client.service_is_ready():
                break
        if future.done():
            return future.result()
        client.remove_pending_request(future)
    return None


def silence(client: Any, timeout: float) -> str:
    """Why `client`'s call got no answer within `timeout` seconds, naming the resolved service."""
    why = "did not answer" if client.service_is_ready() else "not available: no answer"
    return f"service '{client.service_name}' {why} within {timeout:g}s"
