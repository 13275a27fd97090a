"""``sugar web``'s server without a browser and without ROS: its pages, state and stream, and hostile requests
(bad paths, traversal, huge bodies, other hosts and origins, a flood of connections on 127.0.0.1): each gets a
4xx (or 503 past a bound), nothing changes, and the server answers afterwards. A slow stream is dropped."""

from __future__ import annotations

import http.client
import json
import socket
import time
from collections.abc import Iterator
from typing import Any

import pytest

from ros_sugar.testing import wait_for
from ros_sugar_monitor.web.server import MAX_BODY, WebServer
from ros_sugar_monitor.web.state import WebState

WAIT = 10.0


class FakeActor:
    def __init__(self) -> None:
        self.calls: list[tuple[Any, ...]] = []

    def restart(self, component: str) -> tuple[bool, str]:
        self.calls.append(("restart", component))
        return True, f"'{component}' restarted"

    def execute_method(self, component: str, method: str, kwargs: dict[str, Any]) -> tuple[bool, str]:
        self.calls.append(("execute_method", component, method, kwargs))
        return True, f"{component}.{method} returned true"


def _row(name: str, lifecycle: str = "active") -> dict[str, Any]:
    return {"name": name, "lifecycle": lifecycle, "level": "HEALTHY", "verdict": "ALIVE", "heartbeat_age": 0.1,
            "restarts": "0", "recovery": "-", "message": "", "stale": False}


def _trace(i: int) -> dict[str, Any]:
    return {"event": "low", "action": "noted", "success": True, "outcome": "ok", "values": {"/b.data": i},
            "latency_s": 0.001, "t": 1000.0 + i, "text": f"trace {i}"}


def _serve(allow_actions: bool = False, **kwargs: Any) -> tuple[WebServer, WebState, FakeActor]:
    state = WebState(allow_actions=allow_actions)
    state.set_components([_row("worker")], 1000.0)
    actor = FakeActor()
    server = WebServer(state, actor=actor, **kwargs)
    server.start_thread()
    return server, state, actor


@pytest.fixture
def served() -> Iterator[tuple[WebServer, WebState, FakeActor]]:
    server, state, actor = _serve()
    yield server, state, actor
    server.stop_thread()


@pytest.fixture
def acting() -> Iterator[tuple[WebServer, WebState, FakeActor]]:
    server, state, actor = _serve(allow_actions=True)
    yield server, state, actor
    server.stop_thread()


def request(port: int, method: str, path: str, body: bytes | None = None,
            headers: dict[str, str] | None = None) -> tuple[int, dict[str, str], bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=WAIT)
    try:
        conn.request(method, path, body=body, headers=headers or {})
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        conn.close()


def post(port: int, body: Any, headers: dict[str, str] | None = None) -> tuple[int, dict[str, Any]]:
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    status, _, text = request(port, "POST", "/api/action", data, {"Content-Type": "application/json",
                                                                   **(headers or {})})
    return status, json.loads(text)


def open_stream(port: int) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=WAIT)
    s.sendall(b"GET /api/stream HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: text/event-stream\r\n\r\n")
    return s


def read_until(s: socket.socket, needle: bytes, seen: bytes = b"") -> bytes:
    deadline = time.monotonic() + WAIT
    while needle not in seen:
        assert time.monotonic() < deadline, seen[-300:]
        chunk = s.recv(65536)
        assert chunk, seen[-300:]
        seen += chunk
    return seen


def test_the_page_and_its_files_with_safe_headers(served: tuple[WebServer, WebState, FakeActor]) -> None:
    server, _, _ = served
    status, headers, body = request(server.port, "GET", "/")
    assert status == 200 and b"<title>sugar web</title>" in body and "text/html" in headers["content-type"]
    assert headers["content-security-policy"].startswith("default-src 'self'") and headers["x-frame-options"] == "DENY"
    for name, kind in (("app.js", "application/javascript"), ("style.css", "text/css")):
        status, headers, body = request(server.port, "GET", f"/static/{name}")
        assert status == 200 and kind in headers["content-type"] and len(body) > 500
    status, _, body = request(server.port, "GET", "/api/state")
    state = json.loads(body)
    assert status == 200 and [c["name"] for c in state["components"]] == ["worker"] and not state["allow_actions"]
    assert [i["text"] for i in state["timeline"]] == ["worker: active HEALTHY"]


@pytest.mark.parametrize("path", ["/static/../setup.py", "/static/%2e%2e/server.py", "/static/..%2fserver.py",
                                  "/static/index.html", "/static/", "/static/app.js/", "/etc/passwd",
                                  "/../../../../etc/passwd", "/static/%00", "/api", "/api/state/x",
                                  "/static/" + "a" * 5000, "//static/app.js"])
def test_bad_paths_are_404(served: tuple[WebServer, WebState, FakeActor], path: str) -> None:
    status, _, body = request(served[0].port, "GET", path)
    assert status in (400, 404), (path, status, body[:200])
    assert b"import " not in body and b"root:" not in body


def test_other_hosts_and_methods_are_refused(served: tuple[WebServer, WebState, FakeActor]) -> None:
    port = served[0].port
    assert request(port, "GET", "/", headers={"Host": "evil.example:80"})[0] == 421  # DNS rebinding
    assert request(port, "GET", "/", headers={"Host": f"localhost:{port}"})[0] == 200
    assert request(port, "DELETE", "/api/state")[0] == 405
    assert request(port, "PUT", "/")[0] == 405


def test_the_stream_sends_the_state_then_each_change(served: tuple[WebServer, WebState, FakeActor]) -> None:
    server, state, _ = served
    s = open_stream(server.port)
    try:
        seen = read_until(s, b"event: timeline")
        assert b"text/event-stream" in seen and b"event: state" in seen
        began = time.monotonic()
        state.on_trace(_trace(7))
        seen = read_until(s, b"trace 7", seen)
        assert time.monotonic() - began < 1.0  # pushed within PUSH_INTERVAL, not at the next poll
        wait_for(lambda: server.streams == 1, WAIT, what="one stream")
    finally:
        s.close()
    wait_for(lambda: server.streams == 0, WAIT, what="the closed stream gone")


def test_a_slow_stream_is_dropped_not_buffered(served: tuple[WebServer, WebState, FakeActor]) -> None:
    server, state, _ = served
    server.queue_size = 4
    s = open_stream(server.port)
    try:
        read_until(s, b"event: timeline")
        wait_for(lambda: server.streams == 1, WAIT, what="the stream")
        loop = server._loop
        assert loop is not None

        def flood() -> None:  # in one loop callback: the stream's writer gets no turn between the pushes
            for i in range(10):
                state.on_trace(_trace(i))
                server._push()

        loop.call_soon_threadsafe(flood)
        wait_for(lambda: server.dropped_clients == 1, WAIT, what="the slow stream dropped")
        read_until(s, b"event: dropped")
        wait_for(lambda: server.streams == 0, WAIT, what="its handler ended")
    finally:
        s.close()
    assert request(server.port, "GET", "/api/state")[0] == 200


def test_actions_are_refused_without_allow_actions(served: tuple[WebServer, WebState, FakeActor]) -> None:
    server, _, actor = served
    status, answer = post(server.port, {"action": "restart", "component": "worker"})
    assert status == 403 and "--allow-actions" in answer["text"] and actor.calls == []


def test_actions_do_what_they_say_with_allow_actions(acting: tuple[WebServer, WebState, FakeActor]) -> None:
    server, _, actor = acting
    assert post(server.port, {"action": "restart", "component": "worker"}) == (
        200, {"ok": True, "text": "'worker' restarted"})
    status, answer = post(server.port, {"action": "execute_method", "component": "worker", "method": "reset",
                                        "kwargs": {"n": 1}})
    assert status == 200 and answer["text"] == "worker.reset returned true"
    assert actor.calls == [("restart", "worker"), ("execute_method", "worker", "reset", {"n": 1})]


@pytest.mark.parametrize(("body", "headers", "status"), [
    (b"{not json", {}, 400),
    (b"[1, 2]", {}, 400),
    ({"action": "rm -rf", "component": "worker"}, {}, 400),
    ({"action": "restart", "component": "ghost"}, {}, 404),
    ({"action": "restart", "component": "../worker"}, {}, 400),
    ({"action": "restart", "component": 7}, {}, 400),
    ({"action": "execute_method", "component": "worker", "method": "_private"}, {}, 400),
    ({"action": "execute_method", "component": "worker", "method": "x; y"}, {}, 400),
    ({"action": "execute_method", "component": "worker", "method": "reset", "kwargs": [1]}, {}, 400),
    ({"action": "restart", "component": "worker"}, {"Origin": "http://evil.example"}, 403),
    ({"action": "restart", "component": "worker"}, {"Content-Type": "text/plain"}, 415),
    ({"action": "restart", "component": "worker"}, {"Content-Type": "application/x-www-form-urlencoded"}, 415),
    (b"{" + b" " * (MAX_BODY + 10) + b"}", {}, 413),
])
def test_hostile_actions_get_a_4xx_and_change_nothing(acting: tuple[WebServer, WebState, FakeActor], body: Any,
                                                       headers: dict[str, str], status: int) -> None:
    server, state, actor = acting
    version = state.version
    got, answer = post(server.port, body, headers)
    assert got == status, answer
    assert actor.calls == [] and state.version == version
    assert request(server.port, "GET", "/api/state")[0] == 200


def test_a_flood_of_connections_is_bounded_and_the_server_lives() -> None:
    server, _, _ = _serve(max_streams=8, max_requests=32)
    sockets: list[socket.socket] = []
    try:
        streams = [open_stream(server.port) for _ in range(12)]
        sockets += streams
        answers = [read_until(s, b"\r\n\r\n") for s in streams]
        assert sum(a.startswith(b"HTTP/1.1 200") for a in answers) == 8
        assert sum(a.startswith(b"HTTP/1.1 503") for a in answers) == 4
        for _ in range(150):  # idle connections that never send a request
            sockets.append(socket.create_connection(("127.0.0.1", server.port), timeout=WAIT))
        half = []
        for _ in range(20):  # requests that never finish their headers
            s = socket.create_connection(("127.0.0.1", server.port), timeout=WAIT)
            s.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n")
            half.append(s)
        sockets += half
        status, _, body = request(server.port, "GET", "/api/state")
        assert status == 200 and json.loads(body)["components"]
        assert server.refused >= 4
    finally:
        for s in sockets:
            s.close()
        wait_for(lambda: server.streams == 0, WAIT, what="the streams closed")
        assert request(server.port, "GET", "/")[0] == 200
        server.stop_thread()
