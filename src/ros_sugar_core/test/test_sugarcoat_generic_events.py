"""Generic events (Sugarcoat 0.7): ``Event(check, check_rate=)``, its JSON (event version 2), `check_truth`,
and the pure `EventPoller` on a fake clock: due times, one check at a time, the firing options."""

from __future__ import annotations

import json
import os.path
from typing import Any

import pytest
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar import actions
from ros_sugar.core import Action, ActionContext, Event, EventDispatcher, EventIndex
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.event import InvalidCheck, check_truth
from ros_sugar.core.event_poller import EventPoller
from ros_sugar.errors import InvalidCondition, InvalidEventOption, InvalidType, SerializationError
from ros_sugar.io import Topic

level = Topic(name="/level", msg_type="Float32", data_timeout=None)
HERE = __name__


def is_high(value: float) -> bool:
    return value > 5.0


def answer(value: Any) -> Any:
    return value


def never() -> bool:
    return False


def test_a_generic_event_holds_its_check_and_rate() -> None:
    """Event(fn) polls fn at 1 Hz by default; Event(Action(fn, args=topic field), check_rate=) reads topics."""
    plain = Event(never)
    assert plain.is_generic and plain.check_rate == 1.0 and plain.name == f"{HERE}:never"
    assert plain.topics == {} and plain.check is not None and plain.check.args == ()
    polled = Event(Action(is_high, args=level.msg.data), check_rate=20, on_change=True, keep_event_delay=0.5)
    assert polled.check_rate == 20.0 and polled.topics == {"/level": level}
    assert polled.options() == {"on_change": True, "handle_once": False, "keep_event_delay": 0.5, "hold_for": 0.0}
    assert polled.evaluate({"/level": RosFloat32(data=7.0)}) is True
    assert polled.evaluate({"/level": RosFloat32(data=1.0)}) is False
    assert polled.evaluate({}) is False  # no data: unknown
    with pytest.raises(InvalidType, match="has a check, not a condition"):
        polled.condition  # noqa: B018
    assert not Event(level).is_generic


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"check_rate": 0}, "check_rate must be a number of Hz > 0"),
    ({"check_rate": -1.0}, "check_rate must be a number of Hz > 0"),
    ({"check_rate": float("inf")}, "check_rate must be a number of Hz > 0"),
    ({"check_rate": "fast"}, "check_rate must be a number of Hz > 0"),
    ({"check_rate": True}, "check_rate must be a number of Hz > 0"),
    ({"on_change": 1}, "on_change must be a bool"),
    ({"keep_event_delay": -1}, "keep_event_delay must be"),
])
def test_bad_generic_event_options_are_refused_naming_the_event(kwargs: dict[str, Any], fragment: str) -> None:
    with pytest.raises(InvalidEventOption, match=fragment) as err:
        Event(never, name="poll", **kwargs)
    assert "event 'poll'" in str(err.value)


class Worker(BaseComponent):
    def _execution_step(self) -> None:
        pass


def test_a_check_is_a_function_not_a_builtin_nor_a_component_method_and_a_condition_takes_no_rate() -> None:
    """Refused at construction, one line each."""
    with pytest.raises(InvalidEventOption, match="check_rate is the polling rate of an event on a function"):
        Event(level.msg.data > 1.0, check_rate=2.0)
    with pytest.raises(InvalidEventOption, match="not a built-in"):
        Event(actions.log(msg="x"), check_rate=1.0)
    with pytest.raises(InvalidEventOption, match="not a component method"):
        Event(Worker("w").broadcast_status, check_rate=1.0)
    with pytest.raises(InvalidType, match="function returning a bool"):
        Event(42)  # type: ignore[arg-type]
    with pytest.raises(InvalidType):
        Event(level.msg.data)  # type: ignore[arg-type]  # a field, not a condition: not taken for a callable


def test_check_truth_reads_a_checks_return() -> None:
    """True/False as they are; None and a missing argument: unknown; anything else: InvalidCheck; a raise
    propagates (the Monitor counts both as unknown)."""
    context = ActionContext(topics={"/level": RosFloat32(data=3.0)})
    for value, expected in ((True, True), (False, False), (None, None)):
        assert check_truth(Event(Action(answer, args=value)), context) is expected
    assert check_truth(Event(Action(answer, args=level.msg.data)), ActionContext()) is None
    for bad in (42, "yes", [True], 1.0):
        with pytest.raises(InvalidCheck, match="a check returns True, False or None"):
            check_truth(Event(Action(answer, args=(bad,))), context)
    with pytest.raises(ZeroDivisionError):
        check_truth(Event(Action(divmod, args=(1, 0))), context)


def test_a_generic_event_round_trips_as_event_version_2_through_the_allowlist() -> None:
    """Version 2 with `check` (the check an action object, its rate); the function loads only if allowed;
    an event on a condition still writes version 1."""
    event = Event(Action(is_high, args=level.msg.data), check_rate=4.0, handle_once=True, name="high")
    data = json.loads(event.to_json())
    assert data["version"] == 2 and "condition" not in data and data["check"]["check_rate"] == 4.0
    assert data["check"]["action"]["function"] == f"{HERE}:is_high"
    back = Event.from_json(event.to_json(), allowed_functions=[f"{HERE}:is_high"])
    assert (back.id, back.name, back.options(), back.check_rate, back.topics) == (
        event.id, "high", event.options(), 4.0, {"/level": level})
    assert back.evaluate({"/level": RosFloat32(data=9.0)}) is True
    assert json.loads(back.to_json()) == data
    with pytest.raises(SerializationError, match="not in the allowlist"):
        Event.from_json(event.to_json())
    assert json.loads(Event(level).to_json())["version"] == 1
    assert Event.from_json(Event(os.path.isdir, check_rate=2).to_json(),
                           allowed_functions=["genericpath:isdir"]).check_rate == 2.0


@pytest.mark.parametrize(("mutate", "fragment"), [
    (lambda d: d.update(version=3), "reads versions 1 (an event on a condition) and 2 (an event on a check), got 3"),
    (lambda d: d.update(condition=d.pop("check")), "unknown field(s) 'condition'"),
    (lambda d: d.update(version=1), "unknown field(s) 'check'"),
    (lambda d: d["check"].update(check_rate=0), "check_rate must be a number of Hz > 0"),
    (lambda d: d["check"].update(check_rate="1"), "check.check_rate: expected int or float"),
    (lambda d: d["check"].update(rate=1), "check: unknown field(s) 'rate'"),
    (lambda d: d["check"].pop("action"), "check: missing field 'action'"),
    (lambda d: d["check"]["action"].update(kind="builtin", name="log", kwargs={"msg": "x"}, function=None),
     "unknown field(s) 'function'"),
])
def test_bad_generic_event_json_is_refused_naming_the_field(mutate: Any, fragment: str) -> None:
    data = json.loads(Event(Action(is_high, args=level.msg.data), check_rate=4.0, name="high").to_json())
    mutate(data)
    with pytest.raises(SerializationError) as err:
        Event.from_dict(data, allowed_functions=[f"{HERE}:is_high"])
    assert fragment in str(err.value)


def test_a_lambda_or_closure_check_cannot_be_written_as_json() -> None:
    """The check crosses processes by module:function only: one line naming the event and why."""
    def local() -> bool:
        return True

    for check, why in ((lambda: True, "it is a lambda"), (local, "closure")):
        with pytest.raises(InvalidEventOption) as err:
            Event(check, check_rate=1.0, name="poll").to_json()
        assert "event 'poll'" in str(err.value) and why in str(err.value) and "\n" not in str(err.value)


def test_the_dispatcher_and_the_poller_each_refuse_the_other_kind_of_event() -> None:
    with pytest.raises(InvalidCondition, match="is polled from a function"):
        EventDispatcher([Event(never, name="poll")])
    with pytest.raises(InvalidCondition, match="is polled from a function"):
        EventIndex([Event(never, name="poll")])
    with pytest.raises(InvalidCondition, match="evaluated on messages"):
        EventPoller([Event(level)])
    twice = Event(never)
    with pytest.raises(InvalidCondition, match="given twice"):
        EventPoller([twice, twice])
    other = Topic(name="/level", msg_type="Int32")
    with pytest.raises(InvalidCondition, match="reads '/level' as std_msgs/msg/Int32"):
        EventPoller([Event(Action(is_high, args=level.msg.data)), Event(Action(is_high, args=other.msg.data))])


# --- the poller, on a fake clock -------------------------------------------------------------------------
def _run(poller: EventPoller, now: float, truth: bool | None) -> list[str]:
    """Every check due at `now` reports `truth`; the names of the events that fired."""
    return [f.event.name for poll in poller.due(now) if (f := poller.done(poll, truth)) is not None]


def test_checks_are_due_on_the_grid_of_their_rate_from_start() -> None:
    """At start, then every 1/rate s (start + k / rate: no drift); a late caller gets one check, at the last
    due time it passed over, not a burst."""
    fast, slow = Event(never, check_rate=10.0, name="fast"), Event(never, check_rate=2.0, name="slow")
    poller = EventPoller([fast, slow])
    assert poller.wake_at() is None and poller.due(100.0) == []  # not started
    poller.start(3.0)
    polls = poller.due(3.0)
    assert [(p.event.name, p.at) for p in polls] == [("fast", 3.0), ("slow", 3.0)]
    for poll in polls:
        poller.done(poll, False)
    assert poller.wake_at() == 3.0 + 1 / 10
    assert poller.due(3.05) == []
    (poll,) = poller.due(poller.wake_at() or 0.0)
    assert (poll.event.name, poll.at) == ("fast", 3.0 + 1 / 10)
    poller.done(poll, False)
    polls = poller.due(4.27)  # late: one check each, at 3 + 12/10 and 3 + 2/2
    assert sorted((p.event.name, p.at) for p in polls) == [("fast", 3.0 + 12 / 10), ("slow", 3.0 + 2 / 2)]
    assert poller.wake_at() == 3.0 + 13 / 10
    assert poller.checks == 5 and poller.skipped == 0
    lone = EventPoller([Event(never, check_rate=10.0)])
    lone.start(3.0)
    for _ in range(10_000):  # a long run stays on the grid
        (poll,) = lone.due(lone.wake_at() or 0.0)
        lone.done(poll, False)
    assert lone.wake_at() == 3.0 + 10_000 / 10 and lone.checks == 10_000


def test_a_check_still_running_is_not_started_again() -> None:
    """A busy check skips its due times (counted) until its result comes; then it is due again."""
    event = Event(never, check_rate=10.0, name="slow_check")
    poller = EventPoller([event])
    poller.start(0.0)
    (first,) = poller.due(0.0)
    assert poller.due(0.11) == [] and poller.due(0.21) == [] and poller.skipped == 2
    assert poller.done(first, True) is not None
    assert [p.at for p in poller.due(0.31)] == [pytest.approx(0.3)]


def test_the_firing_options_apply_to_checks_as_to_conditions() -> None:
    """Level: fires on each TRUE check; on_change: on each rise (the first TRUE counts), UNKNOWN breaks it;
    handle_once: once until reset; keep_event_delay: no firing within it; hold_for: TRUE that long first."""
    names = ("level", "edge", "once", "delay", "hold")
    events = [Event(never, check_rate=10.0, name="level"), Event(never, check_rate=10.0, on_change=True, name="edge"),
              Event(never, check_rate=10.0, handle_once=True, name="once"),
              Event(never, check_rate=10.0, keep_event_delay=0.25, name="delay"),
              Event(never, check_rate=10.0, hold_for=0.15, name="hold")]
    poller = EventPoller(events)
    poller.start(0.0)
    truths = [True, True, None, True, True, False, True, True, True, True]
    fired = {name: [] for name in names}  # type: dict[str, list[int]]
    for i, t in enumerate(truths):
        now = poller.wake_at()  # the caller's timer fires at the wake time
        assert now is not None and now == pytest.approx(i / 10)
        for name in _run(poller, now, t):
            fired[name].append(i)
    assert fired == {"level": [0, 1, 3, 4, 6, 7, 8, 9], "edge": [0, 3, 6], "once": [0], "delay": [0, 3, 6, 9],
                     "hold": [8, 9]}
    poller.reset()
    assert poller.wake_at() is None
    poller.start(5.0)
    assert sorted(_run(poller, 5.0, True)) == ["delay", "edge", "level", "once"]


def test_a_poll_carries_a_snapshot_of_the_topics_its_check_reads() -> None:
    """Only the checks' topics are stored; a poll's data is what was cached at its due time, and its firing
    carries that data (the actions' topic-filled arguments read it)."""
    event = Event(Action(is_high, args=level.msg.data), check_rate=10.0, name="high")
    poller = EventPoller([event])
    poller.on_message("/other", RosFloat32(data=1.0), 0.0)
    poller.on_message("/level", RosFloat32(data=7.0), 0.0)
    poller.start(0.0)
    (poll,) = poller.due(0.0)
    poller.on_message("/level", RosFloat32(data=1.0), 0.05)
    assert dict(poll.data) == {"/level": RosFloat32(data=7.0)}
    assert check_truth(event, ActionContext(topics=poll.data)) is True
    firing = poller.done(poll, True)
    assert firing is not None and firing.data["/level"].data == 7.0 and firing.now == 0.0 and firing.topic is None
    assert dict(firing.values) == {"/level.data": 7.0}  # what the check read, for the trace
    assert poller.topics == {"/level": level} and poller.firings == 1
