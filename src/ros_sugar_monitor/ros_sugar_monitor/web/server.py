"""`WebServer`: the HTTP side of ``sugar web`` (aiohttp): the page, its state, a stream of changes, actions.

Routes (everything else is 404; a method a route does not take is 405):

- ``GET /``: ``index.html``; ``GET /static/app.js``, ``/static/style.css``: the page's two other files,
  from the package (a fixed table of names: no path from a request ever reaches the file system).
- ``GET /api/state``: the whole state (`WebState.view`) with the last timeline items.
- ``GET /api/stream``: server-sent events: ``state`` (the whole view, when it changed, at most every
  `PUSH_INTERVAL` s) and ``timeline`` (the new items). At most `MAX_STREAMS` streams (503 past it);
  each has a queue of `QUEUE_SIZE` messages: a client too slow to take them is dropped (its stream ends;
  its page reconnects and starts from the whole state), never buffered without bound.
- ``POST /api/action``: only with ``allow_actions`` (403 without); a JSON object (``Content-Type:
  application/json``, at most `MAX_BODY` bytes, 413 past it), ``{"action": "restart", "component": NAME}``
  or ``{"action": "execute_method", "component": NAME, "method": NAME, "kwargs": {...}}``; NAME one of the
  components the page shows (404 otherwise). One action at a time (429 while one runs). The answer says
  what was done: ``{"ok": bool, "text": "..."}``.

Safety: bound to 127.0.0.1 unless another host is asked; on a loopback address, a request whose ``Host``
is not a loopback name is refused (421: a page of another site reaching it through DNS rebinding); a POST
whose ``Origin`` is not this server's is refused (403), and one not of JSON is refused (415: a form of
another site cannot send one without a CORS preflight, which this server never answers). Every answer
has ``Content-Security-Policy: default-src 'self'`` and ``X-Frame-Options: DENY``. At most
`MAX_REQUESTS` requests are handled at once (503 past it). A malformed request changes nothing.
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import math
import re
import threading
from collections.abc import Awaitable, Callable
from importlib import resources
from typing import Any, Protocol

from aiohttp import web

from .state import WebState

__all__ = ["MAX_BODY", "MAX_REQUESTS", "MAX_STREAMS", "PUSH_INTERVAL", "QUEUE_SIZE", "Actor", "WebServer"]

MAX_BODY = 16 * 1024  # bytes of a request body
MAX_STREAMS = 16  # live pages at once
MAX_REQUESTS = 64  # requests handled at once (streams included)
QUEUE_SIZE = 64  # messages waiting for one stream
PUSH_INTERVAL = 0.1  # seconds: changes are pushed at most this often
KEEPALIVE = 15.0  # seconds between comments on an idle stream (a dead client is noticed)
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_/]{0,200}$")
_METHOD = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,100}$")
_STATIC = {"app.js": "application/javascript", "style.css": "text/css"}
_HEADERS = {"Content-Security-Policy": "default-src 'self'; img-src 'self' data:; frame-ancestors 'none'",
            "X-Content-Type-Options": "nosniff", "X-Frame-Options": "DENY", "Referrer-Policy": "no-referrer",
            "Cache-Control": "no-store"}


class Actor(Protocol):
    """What the buttons do (`ros_side.RosActor`): each returns (done, what was done or why not)."""

    def restart(self, component: str) -> tuple[bool, str]: ...

    def execute_method(self, component: str, method: str, kwargs: dict[str, Any]) -> tuple[bool, str]: ...


def _static(name: str) -> bytes:
    return resources.files(__package__).joinpath("static", name).read_bytes()


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _host_of(header: str) -> str:
    """The host of a ``Host`` header value (``127.0.0.1:8080`` -> ``127.0.0.1``, ``[::1]:80`` -> ``[::1]``)."""
    if header.startswith("["):
        return header[: header.find("]") + 1]
    return header.rsplit(":", 1)[0] if header.count(":") == 1 else header


def _error(status: int, text: str) -> web.Response:
    return web.json_response({"ok": False, "text": text}, status=status)


_DROPPED = "event: dropped\ndata: {}\n\n"
_BYE = ": bye\n\n"


class _Stream:
    def __init__(self, size: int) -> None:
        self.queue: asyncio.Queue[str] = asyncio.Queue(maxsize=size)

    def end(self, last: str) -> None:
        """What is queued is forgotten; `last` is the stream's last message."""
        while not self.queue.empty():
            self.queue.get_nowait()
        self.queue.put_nowait(last)


class WebServer:
    """``WebServer(state, host="127.0.0.1", port=0, actor=None)``; `start_thread` serves on a thread of its
    own and returns the port; `stop_thread` ends it."""

    def __init__(self, state: WebState, *, host: str = "127.0.0.1", port: int = 0, actor: Actor | None = None,
                 max_streams: int = MAX_STREAMS, max_requests: int = MAX_REQUESTS, queue_size: int = QUEUE_SIZE,
                 push_interval: float = PUSH_INTERVAL) -> None:
        self.state = state
        self.host, self.port = host, port
        self.actor = actor
        self.max_streams, self.max_requests, self.queue_size = max_streams, max_requests, queue_size
        self.push_interval = push_interval
        self._streams: set[_Stream] = set()
        self._in_flight = 0
        self._acting = False
        self.dropped_clients = 0
        self.refused = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._runner: web.AppRunner | None = None
        self._thread: threading.Thread | None = None
        self._stopped: asyncio.Event | None = None
        self._push_pending = False
        self._pushed_version = -1
        self._pushed_seq = 0
        self._files = {name: _static(name) for name in ("index.html", *_STATIC)}

    # --- the app ------------------------------------------------------------------------------------
    def app(self) -> web.Application:
        app = web.Application(client_max_size=MAX_BODY, middlewares=[self._guard])
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static_file)
        app.router.add_get("/api/state", self._state)
        app.router.add_get("/api/stream", self._stream)
        app.router.add_post("/api/action", self._action)
        return app

    @web.middleware
    async def _guard(self, request: web.Request,
                     handler: Callable[[web.Request], Awaitable[web.StreamResponse]]) -> web.StreamResponse:
        if self._in_flight >= self.max_requests:
            self.refused += 1
            return _error(503, "too many requests at once")
        if _is_loopback(self.host) and not _is_loopback(_host_of(request.headers.get("Host", ""))):
            return _error(421, "this server answers to a loopback Host only")
        self._in_flight += 1
        try:
            response = await handler(request)
        except web.HTTPException as exc:  # 404, 405, 413 (a body too large) ...
            response = _error(exc.status, exc.reason)
        finally:
            self._in_flight -= 1
        if not response.prepared:
            response.headers.update(_HEADERS)
        return response

    async def _index(self, request: web.Request) -> web.Response:
        return web.Response(body=self._files["index.html"], content_type="text/html", charset="utf-8")

    async def _static_file(self, request: web.Request) -> web.Response:
        name = request.match_info["name"]
        if name not in _STATIC:
            return _error(404, "no such file")
        return web.Response(body=self._files[name], content_type=_STATIC[name], charset="utf-8")

    async def _state(self, request: web.Request) -> web.Response:
        return web.json_response({**self.state.view(), "timeline": self.state.timeline_since(0)}, dumps=_json)

    async def _stream(self, request: web.Request) -> web.StreamResponse:
        if len(self._streams) >= self.max_streams:
            self.refused += 1
            return _error(503, f"at most {self.max_streams} live pages at once")
        stream = _Stream(self.queue_size)
        response = web.StreamResponse(headers={**_HEADERS, "Content-Type": "text/event-stream",
                                               "X-Accel-Buffering": "no"})
        await response.prepare(request)
        view = self.state.view()
        self._streams.add(stream)
        try:
            await response.write(_event("state", view))
            await response.write(_event("timeline", self.state.timeline_since(0)))
            while True:
                try:
                    message = await asyncio.wait_for(stream.queue.get(), KEEPALIVE)
                except TimeoutError:
                    message = ": keep-alive\n\n"
                await response.write(message.encode())
                if message in (_DROPPED, _BYE):
                    break
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            self._streams.discard(stream)
        return response

    async def _action(self, request: web.Request) -> web.Response:
        if not self.state.allow_actions or self.actor is None:
            return _error(403, "read-only: start sugar web with --allow-actions for the buttons that act")
        origin = request.headers.get("Origin")
        if origin is not None and origin != f"http://{request.headers.get('Host', '')}":
            return _error(403, f"a request from another origin ({origin[:80]}) is refused")
        if request.content_type != "application/json":
            return _error(415, "a JSON body (Content-Type: application/json) is expected")
        try:
            body = await request.json()
        except ValueError:
            return _error(400, "the body is not JSON")
        if not isinstance(body, dict):
            return _error(400, "the body must be a JSON object")
        action, component = body.get("action"), body.get("component")
        if action not in ("restart", "execute_method"):
            return _error(400, "action must be 'restart' or 'execute_method'")
        if not isinstance(component, str) or not _NAME.match(component):
            return _error(400, "component must be a component's name")
        if component not in self.state.component_names():
            return _error(404, f"no component '{component}' is shown")
        method, kwargs = body.get("method"), body.get("kwargs", {})
        if action == "execute_method" and (not isinstance(method, str) or not _METHOD.match(method)):
            return _error(400, "method must be a public method's name (letters, digits, '_'; not starting with '_')")
        if not isinstance(kwargs, dict):
            return _error(400, "kwargs must be a JSON object")
        if self._acting:
            return _error(429, "another action is running")
        self._acting = True
        actor = self.actor
        try:
            loop = asyncio.get_running_loop()
            if action == "restart":
                ok, text = await loop.run_in_executor(None, actor.restart, component)
            else:
                assert isinstance(method, str)
                ok, text = await loop.run_in_executor(None, actor.execute_method, component, method, kwargs)
        finally:
            self._acting = False
        return web.json_response({"ok": ok, "text": text}, status=200 if ok else 502)

    # --- pushing --------------------------------------------------------------------------------------
    def changed(self) -> None:
        """Called by the state's listener (any thread): a push is scheduled, coalesced."""
        loop = self._loop
        if loop is None or self._push_pending:
            return
        self._push_pending = True
        try:
            loop.call_soon_threadsafe(self._schedule_push)
        except RuntimeError:  # the loop is closed
            pass

    def _schedule_push(self) -> None:
        assert self._loop is not None
        self._loop.call_later(self.push_interval, self._push)

    def _push(self) -> None:
        self._push_pending = False
        messages = []
        items = self.state.timeline_since(self._pushed_seq, limit=10**9)
        if items:
            self._pushed_seq = items[-1]["seq"]
            messages.append(_event("timeline", items).decode())
        if self.state.version != self._pushed_version:
            view = self.state.view()
            self._pushed_version = view["version"]
            messages.append(_event("state", view).decode())
        for stream in list(self._streams):
            for message in messages:
                try:
                    stream.queue.put_nowait(message)
                except asyncio.QueueFull:  # too slow: dropped, not buffered without bound
                    self.dropped_clients += 1
                    self._streams.discard(stream)
                    stream.end(_DROPPED)  # its page reconnects and starts from the whole state
                    break

    # --- running --------------------------------------------------------------------------------------
    async def start(self) -> int:
        """Serve on the running loop; the port bound (``port=0``: one the system gives)."""
        self._loop = asyncio.get_running_loop()
        self._stopped = asyncio.Event()
        self._runner = web.AppRunner(self.app(), handle_signals=False, access_log=None, keepalive_timeout=5.0,
                                     handler_cancellation=True,
                                     shutdown_timeout=1.0)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port, backlog=128)
        await site.start()
        self.port = int(self._runner.addresses[0][1])
        self.state.listener = self.changed
        return self.port

    async def stop(self) -> None:
        self.state.listener = None
        for stream in list(self._streams):
            stream.end(_BYE)
        if self._runner is not None:
            await self._runner.cleanup()

    async def serve_until(self, stop: asyncio.Event) -> None:
        await stop.wait()
        await self.stop()

    def start_thread(self, timeout: float = 10.0) -> int:
        """Serve on a thread of its own (an event loop there); the port, once listening."""
        ready = threading.Event()
        failure: list[BaseException] = []

        async def main() -> None:
            try:
                await self.start()
            except BaseException as exc:
                failure.append(exc)
                ready.set()
                return
            ready.set()
            assert self._stopped is not None
            await self.serve_until(self._stopped)

        self._thread = threading.Thread(target=asyncio.run, args=(main(),), name="sugar-web", daemon=True)
        self._thread.start()
        if not ready.wait(timeout):
            raise TimeoutError(f"sugar web: not listening after {timeout} s")
        if failure:
            raise failure[0]
        return self.port

    def stop_thread(self, timeout: float = 5.0) -> None:
        loop, stopped = self._loop, self._stopped
        if loop is not None and stopped is not None and self._thread is not None:
            try:
                loop.call_soon_threadsafe(stopped.set)
            except RuntimeError:
                pass
            self._thread.join(timeout)

    @property
    def streams(self) -> int:
        return len(self._streams)


def _finite(data: Any) -> Any:
    """`data` with NaN and infinities as strings (JSON has none)."""
    if isinstance(data, float) and not math.isfinite(data):
        return str(data)
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    return data


def _json(data: Any) -> str:
    try:
        return json.dumps(data, separators=(",", ":"), allow_nan=False, default=str)
    except ValueError:
        return json.dumps(_finite(data), separators=(",", ":"), allow_nan=False, default=str)


def _event(name: str, data: Any) -> bytes:
    return f"event: {name}\ndata: {_json(data)}\n\n".encode()
