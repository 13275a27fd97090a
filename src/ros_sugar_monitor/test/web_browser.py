"""Headless Chromium driven over the Chrome DevTools protocol (aiohttp's WebSocket client), for the tests of
``sugar web``. Chromium is Debian's (``apt-get install chromium``; scripts/setup-browser.sh installs it).

``with Browser(tmp_path) as b: b.open(url); b.eval("document.title"); b.screenshot(path)``. The browser
is a child process with a fresh profile directory, killed and reaped at exit.
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import aiohttp

INSTALL = ("headless Chromium is not installed: as root, run scripts/setup-browser.sh (apt-get install -y chromium), "
           "or `make test`, which runs it")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-default-apps", "--disable-extensions", "--mute-audio", "--remote-debugging-port=0",
         "--window-size=1400,1150", "--hide-scrollbars"]


def chromium() -> str:
    """The Chromium executable, or AssertionError saying how to install it."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    raise AssertionError(INSTALL)


class Browser:
    def __init__(self, profile: Path, timeout: float = 20.0) -> None:
        self.timeout = timeout
        profile.mkdir(parents=True, exist_ok=True)
        self._proc = subprocess.Popen([chromium(), *FLAGS, f"--user-data-dir={profile}", "about:blank"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, name="cdp", daemon=True)
        self._thread.start()
        self._ids = itertools.count(1)
        self._waiting: dict[int, asyncio.Future[Any]] = {}
        try:
            port_file = profile / "DevToolsActivePort"
            deadline = time.monotonic() + timeout
            while not port_file.exists() or not port_file.read_text().strip():
                if self._proc.poll() is not None or time.monotonic() > deadline:
                    raise AssertionError(f"chromium did not start (exit {self._proc.poll()})")
                time.sleep(0.05)
            self._port = int(port_file.read_text().split()[0])
            self._run(self._connect())
        except BaseException:
            self.close()
            raise

    def _run(self, coro: Any, timeout: float | None = None) -> Any:
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result(timeout or self.timeout)

    async def _connect(self) -> None:
        self._session = aiohttp.ClientSession()
        async with self._session.get(f"http://127.0.0.1:{self._port}/json/list") as r:
            targets = await r.json()
        page = next(t for t in targets if t.get("type") == "page")
        self._ws = await self._session.ws_connect(page["webSocketDebuggerUrl"], max_msg_size=64 * 1024 * 1024)
        self._reader = asyncio.ensure_future(self._read())

    async def _read(self) -> None:
        async for message in self._ws:
            data = json.loads(message.data)
            future = self._waiting.pop(data.get("id", -1), None)
            if future is not None and not future.done():
                future.set_result(data)

    async def _call(self, method: str, params: dict[str, Any]) -> Any:
        i = next(self._ids)
        future: asyncio.Future[Any] = self._loop.create_future()
        self._waiting[i] = future
        await self._ws.send_str(json.dumps({"id": i, "method": method, "params": params}))
        data = await future
        if "error" in data:
            raise AssertionError(f"{method}: {data['error']}")
        return data["result"]

    def call(self, method: str, **params: Any) -> Any:
        return self._run(self._call(method, params))

    def open(self, url: str) -> None:
        self.call("Emulation.setDeviceMetricsOverride", width=1400, height=1150, deviceScaleFactor=1, mobile=False)
        self.call("Page.navigate", url=url)

    def eval(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise AssertionError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait(self, expression: str, timeout: float = 20.0, what: str = "") -> Any:
        """The value of `expression` once truthy (evaluated every 20 ms), else AssertionError."""
        deadline = time.monotonic() + timeout
        last: Any = None
        while time.monotonic() < deadline:
            try:
                last = self.eval(expression)
            except AssertionError:  # the page is loading
                last = None
            if last:
                return last
            time.sleep(0.02)
        raise AssertionError(f"{what or expression}: not seen within {timeout} s (last: {last!r})")

    def screenshot(self, path: Path) -> None:
        data = self.call("Page.captureScreenshot", format="png", captureBeyondViewport=False)["data"]
        path.write_bytes(base64.b64decode(data))

    def close(self) -> None:
        async def shut() -> None:
            if getattr(self, "_ws", None) is not None:
                await self._ws.close()
            if getattr(self, "_session", None) is not None:
                await self._session.close()

        try:
            self._run(shut(), timeout=5.0)
        except Exception:
            pass
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(5.0)
        try:
            os.killpg(self._proc.pid, signal.SIGKILL)  # the browser and its renderers, zygotes, GPU process
        except ProcessLookupError:
            pass
        self._proc.wait(10.0)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
