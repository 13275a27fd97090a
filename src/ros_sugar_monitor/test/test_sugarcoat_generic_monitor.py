"""Generic events in a real Monitor node (this process): checks polled off the executor, a check that raises,
hangs or returns junk counts as unknown (logged, the node goes on), and the parameters carry the check."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from typing import Any

import pytest
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float32

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.io import Topic
from ros_sugar.testing import Recorder, Spinning, wait_for
from ros_sugar_monitor import Monitor
from ros_sugar_monitor._monitor_params import monitor_arguments
from ros_sugar_monitor.recipe_params import InvalidRecipe, recipe_params
from ros_sugar_msgs.msg import EventTrace

WAIT = 10.0
level = Topic(name="/gm/level", msg_type="Float32", data_timeout=None)
_FOREVER = threading.Event()
_THREADS: list[str] = []


def flaky(value: float) -> Any:
    """Raises below 0, answers junk at 0, hangs at 13, else value > 5 (and notes the thread it ran on)."""
    _THREADS.append(threading.current_thread().name)
    if value < 0:
        raise RuntimeError(f"bad level {value}")
    if value == 0:
        return "yes"
    if value == 13:
        _FOREVER.wait()
    return value > 5.0


def test_checks_that_raise_hang_or_answer_junk_are_unknown_and_the_monitor_goes_on(ros_context: Context) -> None:
    """-1 (raises), 0 (junk), 13 (hangs past the deadline) fire nothing; 7 then fires once (on_change) with the
    checked value in its action; each check ran on the checks' runner, never on the executor thread."""
    event = Event(Action(flaky, args=level.msg.data), check_rate=20.0, on_change=True, name="high")
    monitor = Monitor(events_actions={event: actions.publish_message(topic=Topic(name="/gm/out", msg_type="Float32"),
                                                                      msg=Float32(data=1.0))},
                      action_timeout=0.5)
    assert monitor.events == (event,)
    monitor.init_node(context=ros_context)
    source = Node("gm_source", context=ros_context)
    traces = Recorder(source, EventTrace, "/sugar/events")
    out = Recorder(source, Float32, "/gm/out")
    pub = source.create_publisher(Float32, level.name, 10)
    try:
        with Spinning(ros_context, monitor, source):
            wait_for(lambda: pub.get_subscription_count() > 0, WAIT, what="the monitor on /gm/level")
            for value in (-1.0, 0.0, 13.0):
                pub.publish(Float32(data=value))
                checked = len(_THREADS)
                wait_for(lambda: len(_THREADS) > checked + 2, WAIT, what=f"checks of {value}")  # noqa: B023
            assert traces.snapshot() == [] and monitor._polling.poller.firings == 0
            pub.publish(Float32(data=7.0))
            wait_for(lambda: out.snapshot(), WAIT, what="the firing's action")
            (trace,) = wait_for(lambda: traces.snapshot(), WAIT, what="the trace")
            assert (trace.event_name, trace.action_name, trace.success) == ("high", "publish_message", True)
            assert json.loads(trace.values_json) == {"/gm/level.data": 7.0}
            checked = len(_THREADS)
            wait_for(lambda: len(_THREADS) > checked + 3, WAIT, what="more checks of 7")
            assert len(traces.snapshot()) == 1 and monitor._polling.poller.firings == 1
        assert {t.rsplit("-", 1)[0] for t in _THREADS} <= {"monitor-checks"}, set(_THREADS)
    finally:
        _FOREVER.set()
        monitor.destroy_node()
        source.destroy_node()


def test_a_generic_event_crosses_the_parameters_with_its_function_allowed() -> None:
    """Multi-process: the Monitor's events carry the check (version 2), allowed_functions names it, and the
    Monitor's arguments load it back, polled at the same rate; a lambda check is refused, one line."""
    event = Event(Action(flaky, args=level.msg.data), check_rate=4.0, handle_once=True, name="high")
    params = recipe_params([], [(event, [actions.log(msg="high")])]).monitor.params
    assert json.loads(params["allowed_functions"]) == [f"{__name__}:flaky"]
    (written,) = json.loads(params["events"])
    assert written["version"] == 2 and written["check"]["action"]["function"] == f"{__name__}:flaky"
    (loaded,) = monitor_arguments(params)["events_actions"]
    assert (loaded.id, loaded.check_rate, loaded.options(), loaded.topics) == (event.id, 4.0, event.options(),
                                                                               {level.name: level})
    with pytest.raises(InvalidRecipe) as err:
        recipe_params([], [(Event(lambda: True, name="always"), [actions.log(msg="x")])])
    assert "event 'always'" in str(err.value) and "lambda" in str(err.value) and "\n" not in str(err.value)


@pytest.fixture(autouse=True)
def _fresh_threads() -> Iterator[None]:
    _THREADS.clear()
    yield


def test_a_check_defined_in_the_recipe_script_is_written_under_the_name_its_process_imports() -> None:
    """A check of ``__main__`` (the recipe run as a script) crosses by the recipe's module name, as its actions
    do; the event keeps its id, options and rate, and the allowlist names the check."""
    def check() -> bool:
        return True

    check.__module__, check.__qualname__ = "__main__", "check"
    event = Event(check, check_rate=3.0, on_change=True, name="main_check")
    monitor = recipe_params([], [(event, [actions.log(msg="x")])]).monitor
    (written,) = json.loads(monitor.params["events"])
    ref = written["check"]["action"]["function"]
    assert ref.endswith(":check") and not ref.startswith("__main__:"), ref
    assert json.loads(monitor.params["allowed_functions"]) == [ref]
    assert (written["id"], written["options"]["on_change"], written["check"]["check_rate"]) == (event.id, True, 3.0)
    assert event.check is not None and event.check.name == "__main__:check"  # the recipe's object is untouched
