"""The seed's fallback example, verbatim, under a fault a restart does not fix and under one it fixes,
through the Launcher in both modes, watched on sugar/recoveries (issue 15, item 1)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from faulty_components import AlwaysBroken, FixedByRestart
from rclpy.context import Context
from rclpy.node import Node

from ros_sugar.core import Action, BaseComponentConfig, ComponentFallbacks, Fallback
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import RecoveryPolicy
from ros_sugar.core.recovery_record import RECOVERIES_TOPIC
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Launcher
from ros_sugar_msgs.msg import RecoveryEpisode

_HERE = Path(__file__).resolve().parent
CONFIG = BaseComponentConfig(recovery=RecoveryPolicy(verify_for=1.0))


@pytest.fixture
def records(ros_context: Context) -> Iterator[Recorder]:
    node = Node("recovery_probe", context=ros_context)
    recorder = Recorder(node, RecoveryEpisode, f"/{RECOVERIES_TOPIC}", depth=200)
    with Spinning(ros_context, node):
        yield recorder
    node.destroy_node()


def _closed(recorder: Recorder, name: str) -> list[RecoveryEpisode]:
    return [m for m in recorder.snapshot() if m.component == name and m.source == "fallbacks" and m.closed]


def _run(component: BaseComponent, multiprocessing: bool, until: Callable[[], object], what: str) -> None:
    launcher = Launcher(activation_timeout=20.0)
    launcher.add_pkg(components=[component], multiprocessing=multiprocessing)
    launcher.start()
    try:
        wait_for(until, 30.0, what=what)
    finally:
        launcher.stop()


@pytest.mark.parametrize("multiprocessing", [False, True], ids=["threaded", "multiprocess"])
def test_a_persistent_fault_restarts_three_times_then_shuts_down_then_gives_up(
        multiprocessing: bool, records: Recorder, importable_here: None) -> None:
    """The step raises on every run: exactly 3 restarts, then shutdown, then the give-up, in one episode
    (before, a restart returned True, re-armed the chain, and restarted every 20 ms for ever)."""
    component = AlwaysBroken("broken", config=CONFIG)
    fallbacks = ComponentFallbacks(on_component_fail=Fallback(
        action=[Action(component.restart), Action(component.shutdown)], max_retries=3))
    component.fallbacks = fallbacks
    _run(component, multiprocessing, lambda: _closed(records, "broken"), "the episode to close")
    [episode] = _closed(records, "broken")
    actions = [a.action.rsplit(".", 1)[-1] for a in episode.attempts]
    assert actions == ["restart"] * 3 + ["shutdown"], actions
    assert [a.outcome for a in episode.attempts] == ["unverified"] * 4
    assert episode.state == "gave_up" and episode.episode == 1
    assert "encoder cable cut" in episode.trigger
    assert episode.escalations[0].endswith("restart x3 spent -> broken.shutdown"), episode.escalations
    assert episode.instance_id  # the process instance it is about
    # one episode only, whatever was published after the give-up
    assert {m.episode for m in records.snapshot() if m.component == "broken"} == {1}


@pytest.mark.parametrize("multiprocessing", [False, True], ids=["threaded", "multiprocess"])
def test_a_fault_one_restart_fixes_is_one_restart_then_recovered(
        multiprocessing: bool, records: Recorder, importable_here: None) -> None:
    """The step raises until the first restart: one restart, verified through the window, the episode
    closed as recovered (the chain re-armed for the next one)."""
    component = FixedByRestart("fixable", config=CONFIG)
    component.fallbacks = ComponentFallbacks(on_component_fail=Fallback(
        action=[Action(component.restart), Action(component.shutdown)], max_retries=3))
    _run(component, multiprocessing, lambda: _closed(records, "fixable"), "the episode to close")
    [episode] = _closed(records, "fixable")
    assert [(a.action.rsplit(".", 1)[-1], a.outcome) for a in episode.attempts] == [("restart", "verified")]
    assert episode.state == "recovered" and episode.detail == "verified: healthy through the window"
