"""The Monitor process spins on rclpy's EventsExecutor (main thread only; $SUGAR_EVENTS_EXECUTOR=0 turns it off);
every other `spin_node` keeps the SingleThreadedExecutor. That it still runs actions on worker threads and exits
on SIGINT is test_monitor_process's (rclpy's EventsExecutor.spin() stalls every other thread: spin_once is used)."""

from __future__ import annotations

import threading

import pytest
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from ros_sugar_monitor._spin import EVENTS_EXECUTOR_ENV, _executor


def _kind(context: Context, events: bool) -> str:
    executor = _executor(context, events)
    try:
        return "single" if isinstance(executor, SingleThreadedExecutor) else type(executor).__name__
    finally:
        executor.shutdown(timeout_sec=0)


def test_events_executor_on_the_main_thread_when_asked(ros_context: Context, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(EVENTS_EXECUTOR_ENV, raising=False)
    assert _kind(ros_context, True) == "EventsExecutor"
    assert _kind(ros_context, False) == "single"
    monkeypatch.setenv(EVENTS_EXECUTOR_ENV, "0")
    assert _kind(ros_context, True) == "single"


def test_never_on_another_thread(ros_context: Context, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(EVENTS_EXECUTOR_ENV, raising=False)
    got: list[str] = []
    thread = threading.Thread(target=lambda: got.append(_kind(ros_context, True)))
    thread.start()
    thread.join(10.0)
    assert got == ["single"]
