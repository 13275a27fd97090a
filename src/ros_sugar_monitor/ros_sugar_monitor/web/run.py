"""``sugar web`` and ``sugar web --replay RECORDING TARGET``: serve until SIGINT or SIGTERM (exit 0).

Live: a `WebNode` on a Context of its own, spun by a `SpinThread`; the aiohttp server on this (the main)
thread's event loop, which takes the signals (rclpy's handlers are not installed). Replay: the recording
is run through the recipe's events (`cli.replay.replay`, as ``sugar replay``) once, and the page steps
through its timeline; no ROS node.
"""

from __future__ import annotations

import asyncio
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from .server import WebServer
from .state import WebState

__all__ = ["run_live", "run_replay", "serve", "url"]


def url(host: str, port: int) -> str:
    return f"http://{f'[{host}]' if ':' in host else host}:{port}/"


async def serve(server: WebServer, out: TextIO, what: str) -> None:
    """Serve until SIGINT or SIGTERM."""
    port = await server.start()
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    mode = "actions enabled (--allow-actions)" if server.state.allow_actions else "read-only"
    print(f"sugar web: {what} at {url(server.host, port)} ({mode}; Ctrl-C to quit)", file=out, flush=True)
    await server.serve_until(stop)


def run_live(host: str, port: int, namespace: str, allow_actions: bool, ros_args: Sequence[str]) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    from rclpy.utilities import try_shutdown

    from ros_sugar.core.spin_thread import SpinThread

    from .ros_side import RosActor, WebNode

    context = Context()
    rclpy.init(args=["sugar", *ros_args], context=context, signal_handler_options=SignalHandlerOptions.NO)
    spin: SpinThread | None = None
    try:
        state = WebState(mode="live", allow_actions=allow_actions, source="/" + namespace.strip("/"))
        node = WebNode(context, state, namespace=namespace)
        actor = RosActor(node) if allow_actions else None
        spin = SpinThread(context, node, name="sugar-web")
        server = WebServer(state, host=host, port=port, actor=actor)
        asyncio.run(serve(server, sys.stdout, f"watching namespace {state.source}"))
    finally:
        if spin is not None:
            spin.close(2.0)
        try_shutdown(context=context)
    return 0


def replay_state(target: str, recording: str | Path) -> WebState:
    """The state of the page of `recording` replayed through `target`'s events."""
    from ..cli.recipe_file import load_recipe
    from ..cli.replay import TimelineEntry, entry_line, replay

    loaded = load_recipe(target)
    pairs = loaded.launcher.events_actions
    entries: list[TimelineEntry] = []
    result = replay(pairs, recording, on_firing=entries.append)
    origin = (result.start_ns or 0) / 1e9
    state = WebState(mode="replay", source=str(recording))
    series: dict[str, Any] = {label: [(origin + t, v) for t, v in s.points] for label, s in result.series.items()}
    events: list[dict[str, Any]] = [{"name": e.name, "id": e.id, "polled": e.is_generic, "options": e.options(),
               "condition": f"polled at {e.check_rate:g} Hz" if e.is_generic else str(e.condition),
               "tree": None, "holds": [], "truth": None, "fired": None} for e, _ in pairs]
    state.load_replay({"recording": str(recording), "messages": result.messages, "start_ns": result.start_ns,
                       "end_ns": result.end_ns, "firings": len(entries), "missing_topics": result.missing_topics},
                      [{**e.to_dict(), "t": e.log_time / 1e9, "text": entry_line(e)} for e in entries],
                      series, events)
    return state


def run_replay(host: str, port: int, target: str, recording: str) -> int:
    began = time.monotonic()
    state = replay_state(target, recording)
    print(f"sugar web: replayed {recording} through {target} in {time.monotonic() - began:.2f} s", flush=True)
    asyncio.run(serve(WebServer(state, host=host, port=port), sys.stdout, f"replay of {recording}"))
    return 0
