"""The threaded Launcher's spins: every node is made before any executor spins, and stop() never destroys
a node under a spin that has not ended (it is bounded, and leaves that node, saying so)."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import pytest
from rclpy.node import Node

from ros_sugar.core import spin_thread
from ros_sugar.core.base_component import BaseComponent
from ros_sugar_monitor import run_common as launcher_module
from ros_sugar_monitor.launcher import Launcher

WAIT = 10.0


def test_no_node_is_made_while_an_executor_spins(monkeypatch: pytest.MonkeyPatch) -> None:
    """Node() in one context while executors spin in others is where the start-up freeze was seen."""
    made_while_spinning: list[str] = []
    original = Node.__init__

    def recording(self: Node, node_name: str, *args: Any, **kwargs: Any) -> None:
        with spin_thread._live_lock:
            if [s for s in spin_thread._live if s.alive]:
                made_while_spinning.append(node_name)
        original(self, node_name, *args, **kwargs)

    monkeypatch.setattr(Node, "__init__", recording)
    launcher = Launcher(activation_timeout=20.0)
    launcher.add_pkg(components=[BaseComponent("spins_a"), BaseComponent("spins_b")])
    try:
        launcher.start()
        assert launcher.components[0].lifecycle_state == "active"
    finally:
        launcher.stop()
    assert made_while_spinning == []


class _Stuck(BaseComponent):
    """A timer callback that blocks on the executor thread until released (a callback that does not return)."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.entered, self.release = threading.Event(), threading.Event()

    def init_node(self, *, context: Any = None, **node_kwargs: Any) -> None:
        super().init_node(context=context, **node_kwargs)

        def tick() -> None:
            if not self.release.is_set():
                self.entered.set()
                self.release.wait(WAIT * 3)

        self.stuck_timer = self.create_timer(0.05, tick)


def test_stop_leaves_a_node_whose_spin_does_not_end_and_returns_in_time(monkeypatch: pytest.MonkeyPatch,
                                                                        caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setattr(launcher_module, "SPIN_STOP_TIMEOUT", 0.5)
    stuck, fine = _Stuck("spins_stuck"), BaseComponent("spins_fine")
    launcher = Launcher(activation_timeout=20.0)
    launcher.add_pkg(components=[stuck, fine])
    try:
        launcher.start()
        assert stuck.entered.wait(WAIT)
        began = time.monotonic()
        with caplog.at_level(logging.WARNING):
            launcher.stop()
        took = time.monotonic() - began
        assert took < launcher_module.WIND_DOWN_TIMEOUT + 3.0, took
        assert stuck.get_name() == "spins_stuck"  # not destroyed under its live spin
        assert spin_thread.is_spun(stuck) and not spin_thread.is_spun(fine)
        assert "left, not destroyed under it" in caplog.text
    finally:
        stuck.release.set()
    spin = next(s for s in list(spin_thread._live) if stuck in s.nodes)
    assert spin.close(WAIT)  # released: its spin ends, and only now is the node destroyed
