"""Event firing options on a fake clock: edges, once, throttle, debounce, and their mixes."""

from __future__ import annotations

from collections.abc import Sequence

import pytest
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar.core import Event, EventTrigger, TopicCache
from ros_sugar.errors import InvalidEventOption
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32

T, F, U = True, False, None


def run(trigger: EventTrigger, steps: Sequence[tuple[float, bool | None]]) -> list[float]:
    """Feed (time, truth) steps; return the times at which the event fired."""
    return [t for t, v in steps if trigger.update(t, v)]


def test_level_triggered_fires_on_every_true_evaluation() -> None:
    """Without options, every TRUE evaluation fires; FALSE and UNKNOWN never do."""
    assert run(EventTrigger(), [(0, T), (1, T), (2, F), (3, U), (4, T)]) == [0, 1, 4]


def test_on_change_fires_on_each_rising_edge_only() -> None:
    """on_change fires on each transition into TRUE; UNKNOWN counts as not-true."""
    steps = [(0, F), (1, T), (2, T), (3, F), (4, T), (5, U), (6, T), (7, T)]
    assert run(EventTrigger(on_change=True), steps) == [1, 4, 6]


def test_on_change_true_at_first_evaluation_fires_once() -> None:
    """The state before the first message counts as not-true."""
    assert run(EventTrigger(on_change=True), [(0, T), (1, T), (2, T)]) == [0]


def test_handle_once_fires_once_until_reset() -> None:
    """handle_once: one firing per bringup; reset() starts a new bringup."""
    trigger = EventTrigger(handle_once=True)
    assert run(trigger, [(0, T), (1, T), (2, F), (3, T)]) == [0]
    trigger.reset()
    assert run(trigger, [(4, T), (5, T)]) == [4]


def test_keep_event_delay_throttles_without_blocking() -> None:
    """keep_event_delay=2: firings at least 2 s apart while TRUE."""
    steps = [(t / 2, T) for t in range(0, 11)]  # every 0.5 s for 5 s
    assert run(EventTrigger(keep_event_delay=2.0), steps) == [0, 2.0, 4.0]


def test_keep_event_delay_with_on_change_drops_edges_inside_the_window() -> None:
    """An edge inside the delay window is dropped, not deferred."""
    steps = [(0, T), (0.5, F), (1.0, T), (1.5, F), (3.0, T)]
    assert run(EventTrigger(on_change=True, keep_event_delay=2.0), steps) == [0, 3.0]


def test_hold_for_needs_an_unbroken_true_span() -> None:
    """hold_for=1: fires once TRUE has lasted 1 s; a FALSE or UNKNOWN restarts the wait."""
    steps = [(0, T), (0.5, T), (0.9, U), (1.0, T), (1.5, T), (2.0, T), (2.5, F), (3.0, T)]
    assert run(EventTrigger(hold_for=1.0), steps) == [2.0]


def test_hold_for_with_on_change_fires_once_per_held_episode() -> None:
    """Debounce plus edge: one firing per TRUE episode that outlasts the hold."""
    steps = [(0, T), (1.0, T), (2.0, T), (3.0, F), (4.0, T), (4.5, F), (5.0, T), (6.5, T)]
    assert run(EventTrigger(hold_for=1.0, on_change=True), steps) == [1.0, 6.5]


def test_wake_at_tells_when_a_hold_completes() -> None:
    """While holding, wake_at is the time the hold completes; otherwise None."""
    trigger = EventTrigger(hold_for=2.0, on_change=True)
    assert trigger.wake_at is None
    trigger.update(10.0, T)
    assert trigger.wake_at == 12.0
    assert trigger.update(12.0, T) is True
    assert trigger.wake_at is None
    trigger.update(13.0, F)
    assert trigger.wake_at is None


def test_event_trigger_uses_the_events_options() -> None:
    """Event.trigger() carries the event's options."""
    topic = Topic(name="/battery_level", msg_type=Float32)
    event = Event(topic.msg.data < 10, on_change=True, hold_for=0.5, keep_event_delay=3, handle_once=True)
    trigger = event.trigger()
    assert (trigger.on_change, trigger.hold_for, trigger.keep_event_delay, trigger.handle_once) == (
        True, 0.5, 3.0, True)


def test_event_on_any_fires_on_each_fresh_message_and_not_on_stale() -> None:
    """Event(topic) is TRUE whenever a fresh message is cached, UNKNOWN once it is stale."""
    topic = Topic(name="/camera_ready", msg_type=Float32, data_timeout=0.5)
    event = Event(topic)
    now = [0.0]
    cache = TopicCache(clock=lambda: now[0])
    trigger = event.trigger()
    assert trigger.update(now[0], event.condition.truth(cache)) is False
    cache.put("/camera_ready", RosFloat32())
    assert trigger.update(now[0], event.condition.truth(cache)) is True
    now[0] = 1.0
    assert trigger.update(now[0], event.condition.truth(cache)) is False


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"keep_event_delay": -1}, "keep_event_delay must be a number of seconds >= 0"),
    ({"hold_for": float("nan")}, "hold_for"),
    ({"hold_for": float("inf")}, "hold_for must be a number of seconds >= 0 and <= 9223372036, got inf"),
    ({"hold_for": 1e10}, "hold_for must be a number of seconds >= 0 and <= 9223372036, got 1"),  # a wait no timer does
    ({"keep_event_delay": 10**400}, "keep_event_delay must be"),  # beyond float: no raw OverflowError
    ({"hold_for": "1"}, "hold_for"),
    ({"on_change": 1}, "on_change must be a bool"),
    ({"handle_once": None}, "handle_once must be a bool"),
    ({"name": ""}, "non-empty string"),
])
def test_bad_event_options_are_named(kwargs: dict[str, object], fragment: str) -> None:
    """An option outside its domain (NaN, inf, an int beyond float) is an InvalidEventOption naming it."""
    topic = Topic(name="/battery_level", msg_type=Float32)
    with pytest.raises(InvalidEventOption, match=fragment):
        Event(topic.msg.data < 10, **kwargs)  # type: ignore[arg-type]


def test_event_refuses_non_conditions() -> None:
    """Event(True) or Event(lambda) is a TypeError."""
    with pytest.raises(TypeError, match="takes a Condition"):
        Event(True)  # type: ignore[arg-type]


def test_event_name_defaults_to_the_condition_text() -> None:
    """An unnamed event is named after its condition."""
    topic = Topic(name="/battery_level", msg_type=Float32)
    assert Event(topic.msg.data < 10).name == "/battery_level.data < 10.0"
    assert Event(topic, name="any_battery").name == "any_battery"
