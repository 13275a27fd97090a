"""``sugar web`` in a real browser (headless Chromium over the DevTools protocol): a threaded recipe runs in
this process, the page shows its components ACTIVE, a firing, "why not" naming the false leaf, and a
component's failure and recovery (asked from the page's own execute_method button, --allow-actions); a
screenshot goes to the test's directory (and, with SUGAR_DOCS_SCREENSHOT=1, to docs/sugar-web.png).

Chromium absent: the test fails saying how to install it (scripts/setup-browser.sh, run by `make test`)."""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32
from web_browser import Browser, chromium

from ros_sugar.core import Action, ComponentFallbacks, Event, Fallback
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.spin_thread import SpinThread
from ros_sugar.io import Topic
from ros_sugar.testing import Spinning, wait_for
from ros_sugar.utils import component_action
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.web.ros_side import RosActor, WebNode
from ros_sugar_monitor.web.server import WebServer
from ros_sugar_monitor.web.state import WebState

WAIT = 20.0
BATTERY = Topic(name="/web_battery", msg_type=Float32, data_timeout=None)
TEMPERATURE = Topic(name="/web_temperature", msg_type=Float32, data_timeout=None)
REPO = Path(__file__).resolve().parents[3]


def noted() -> bool:
    return True


class Flaky(BaseComponent):
    """Fails its algorithm once asked (`fail`, a component action), until its fallback `recover` runs."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.failing = False
        self.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(Action(self.recover)))

    def _execution_step(self) -> None:
        if self.failing:
            self.health_status.set_fail_algorithm(algorithm_names=["web_algo"])

    @component_action
    def fail(self) -> bool:
        self.failing = True
        return True

    @component_action
    def recover(self) -> bool:
        self.failing = False
        self.health_status.set_healthy()
        return True


@pytest.fixture
def recipe() -> Iterator[Launcher]:
    launcher = Launcher()
    worker = Flaky("web_worker")
    launcher.add_pkg(components=[worker, BaseComponent("web_planner")], events_actions={
        Event(BATTERY.msg.data < 20.0, name="web_low_battery", on_change=True): Action(noted),
        Event((BATTERY.msg.data < 20.0) & (TEMPERATURE.msg.data > 50.0), name="web_hot_and_low"): Action(noted),
    })
    launcher.start()
    try:
        yield launcher
    finally:
        launcher.stop()


def test_the_page_shows_components_firings_why_not_and_a_recovery(recipe: Launcher, ros_context: Context,
                                                                   tmp_path: Path) -> None:
    chromium()  # absent: fails here, saying how to install it
    state = WebState(allow_actions=True, source="/")
    web = WebNode(ros_context, state, interval=0.2)
    source = Node("web_source", context=ros_context)
    battery = source.create_publisher(Float32, BATTERY.name, 10)
    temperature = source.create_publisher(Float32, TEMPERATURE.name, 10)
    spin = SpinThread(ros_context, web, name="web-test")
    server = WebServer(state, actor=RosActor(web))
    port = server.start_thread()
    try:
        with Spinning(ros_context, source), Browser(tmp_path / "profile") as browser:
            began = time.monotonic()
            browser.open(f"http://127.0.0.1:{port}/")
            row = 'document.querySelector(\'tr[data-component="{}"]\')'
            for name in ("web_worker", "web_planner"):
                browser.wait(f"{row.format(name)}?.dataset.lifecycle === 'active'", WAIT, f"{name} ACTIVE")
            load = time.monotonic() - began
            browser.wait("!!document.querySelector('[data-event=\"web_low_battery\"]')", WAIT, "the events")
            wait_for(lambda: battery.get_subscription_count() >= 1, WAIT, what="the monitor on /web_battery")

            # a firing: seen on the page, its latency measured in the page (wall clocks of one machine)
            browser.eval("window.seenAt = null; new MutationObserver(() => { if (!window.seenAt && [...document."
                         "querySelectorAll('#timeline li[data-kind=\"firing\"]')].some(li => li.textContent."
                         "includes('web_low_battery'))) window.seenAt = Date.now(); }).observe(document.body, "
                         "{subtree: true, childList: true})")
            sent = time.time()
            battery.publish(Float32(data=10.0))
            seen = browser.wait("window.seenAt", WAIT, "the firing of web_low_battery on the page")
            latency = seen / 1000 - sent
            browser.wait("!!document.querySelector('[data-event=\"web_low_battery\"][data-fired=\"1\"]')", WAIT,
                         "the firing counted in the event's card")
            hold = ("[...document.querySelectorAll('[data-event=\"{}\"] .hold')].map(h => h.dataset.kind + ': ' + "
                    "h.textContent).join('\\n')")
            browser.wait(f"{hold.format('web_low_battery')}.includes('on_change')", WAIT,
                         "on_change waiting for a falling edge")
            # web_hot_and_low: the battery leaf is true, the temperature missing -> unknown, named
            browser.wait(f"{hold.format('web_hot_and_low')}.includes('/web_temperature.data > 50.0: unknown')",
                         WAIT, "why not: the temperature unknown")
            temperature.publish(Float32(data=20.0))
            battery.publish(Float32(data=80.0))
            text = browser.wait(f"{hold.format('web_low_battery')}.includes('/web_battery.data < 20.0: false "
                                f"(value 80.0)') && {hold.format('web_low_battery')}", WAIT,
                                "why not naming the false leaf")
            assert "false:" in text, text
            hot = browser.wait(f"{hold.format('web_hot_and_low')}.includes('value 20.0') && "
                               f"{hold.format('web_hot_and_low')}", WAIT, "both leaves false")
            assert "/web_battery.data < 20.0: false (value 80.0)" in hot and "/web_temperature.data > 50.0: false" \
                in hot, hot

            # the component fails (asked from the page's button) and recovers: its episode on the page
            browser.eval(f"{row.format('web_worker')}.querySelector('input.method').value = 'fail'")
            browser.eval(f"{row.format('web_worker')}.querySelector('button.call').click()")
            said = browser.wait("document.getElementById('action-result').textContent.includes('returned') && "
                                "document.getElementById('action-result').textContent", WAIT, "the button's answer")
            assert "web_worker.fail({}) returned true" in said, said
            browser.wait("[...document.querySelectorAll('#timeline li[data-kind=\"recovery\"]')].some(li => "
                         "li.textContent.includes('web_worker') && li.textContent.includes('recovered'))", WAIT,
                         "the recovery in the timeline")
            browser.wait(f"{row.format('web_worker')}.querySelector('td.recovery').textContent.startsWith("
                         "'recovered (fallbacks')", WAIT, "the component's episode")
            # a lifecycle restart from the page's button: through the restart built-in, said on the page
            browser.eval(f"{row.format('web_planner')}.querySelector('button.restart').click()")
            said = browser.wait("document.getElementById('action-result').textContent.includes('web_planner') && "
                                "!document.getElementById('action-result').textContent.endsWith('…') && "
                                "document.getElementById('action-result').textContent", WAIT, "the restart's answer")
            assert said.startswith("'web_planner' restarted"), said
            browser.wait(f"{row.format('web_planner')}?.dataset.lifecycle === 'active'", WAIT, "web_planner back")
            battery.publish(Float32(data=5.0))  # a second firing, for the picture
            browser.wait("!!document.querySelector('[data-event=\"web_low_battery\"][data-fired=\"2\"]')", WAIT,
                         "the second firing")
            shot = tmp_path / "sugar-web.png"
            browser.screenshot(shot)
            assert shot.stat().st_size > 10_000
            if os.environ.get("SUGAR_DOCS_SCREENSHOT") == "1":
                shutil.copy(shot, REPO / "docs" / "sugar-web.png")
            print(f"\nsugar web: page loaded with components ACTIVE in {load:.2f} s; event-to-page latency "
                  f"{latency * 1e3:.0f} ms; screenshot {shot}")
            assert latency < 2.0, latency
    finally:
        server.stop_thread()
        spin.close(5.0)
        source.destroy_node()


def test_the_page_steps_through_a_replayed_recording(tmp_path: Path) -> None:
    """``sugar web --replay``'s page: the cursor on the last firing, stepped back to the first: the event's count
    and last firing as they were then, the later firing shown as still to come."""
    from test_web_state import _recording

    from ros_sugar_monitor.web.run import replay_state

    chromium()
    recipe, path = _recording(tmp_path)
    server = WebServer(replay_state(str(recipe), path))
    port = server.start_thread()
    try:
        with Browser(tmp_path / "profile") as browser:
            browser.open(f"http://127.0.0.1:{port}/")
            card = "document.querySelector('[data-event=\"low\"]')"
            browser.wait(f"{card}?.dataset.fired === '2'", WAIT, "both firings counted at the end")
            assert "firing 2 of 2" in browser.eval("document.getElementById('cursor-text').textContent")
            browser.eval("document.getElementById('step-back').click()")
            browser.wait(f"{card}?.dataset.fired === '1'", WAIT, "one firing by the first")
            text = browser.eval("document.getElementById('cursor-text').textContent")
            assert text.startswith("firing 1 of 2") and text.endswith("low"), text
            assert "/level.data=4" in browser.eval(f"{card}.querySelector('.last').textContent")
            assert browser.eval("document.querySelectorAll('#timeline li.future').length") == 1
            browser.screenshot(tmp_path / "replay.png")
    finally:
        server.stop_thread()
