"""Sugarcoat's own event-action test scenarios, written as a Sugarcoat user writes them (only the Launcher's
import is Sugar's), importable by every process of the tests (this directory on PYTHONPATH).

`build(multiprocessing=...)` returns the recipe: a `Worker` component whose ``@component_action`` methods
record what they were called with; events on the worker's `status_topic` and on an alternating
``Float64MultiArray`` (OnAny, ==, !=, <, >, contains_any, contains_all, on_change), composed events (a
Topic composed with a Condition), a chain where a ``publish_message`` action makes a second event fire whose
action gets the published value (a single, non-tuple ``args``), a generic event polled from a function with
a topic-filled argument, and fallbacks set with the component's setters.
"""

from __future__ import annotations

from typing import Any

from std_msgs.msg import Float32

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.io import Topic
from ros_sugar.utils import component_action
from ros_sugar_monitor import Launcher
from ros_sugar_msgs.msg import ComponentStatus

WORKER = "sc_worker"
FIRST = [1.0, 2.0, 3.0, 4.0]   # the alternating array: FIRST, SECOND, FIRST, ...
SECOND = [5.0, 6.0, 7.0, 8.0]
CHAINED_VALUE = 0.75
RETURN_KINDS = ("none", "true", "false", "int", "str", "dict")

float_array = Topic(name="/sc/float_array", msg_type="Float64MultiArray", data_timeout=None)  # bare type names
chained = Topic(name="/sc/chained", msg_type="Float32", data_timeout=None)
level = Topic(name="/sc/level", msg_type="Float32", data_timeout=None)


def level_is_high(value: float) -> bool:
    """A generic event's check: polled by the Monitor, its argument read from /sc/level."""
    return value > 5.0


def level_is_low(value: float) -> bool:
    return value < 5.0


class Worker(BaseComponent):
    """Records every call of its actions (`recorded` answers them); its health is set by `fail_algorithm`."""

    def __init__(self, name: str = WORKER, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.values: list[list[Any]] = []

    @component_action
    def record(self, tag: str, value: Any = None) -> bool:
        self.values.append([tag, value])
        return True

    @component_action
    def test_parsing_from_topic(self, value: float) -> bool:
        """Sugarcoat's chained action: gets the value the first event's publish_message published."""
        self.values.append(["parsed", value])
        return True

    @component_action
    def recorded(self) -> bool:
        return self.values  # type: ignore[return-value]  # any JSON value is an answer

    @component_action
    def fail_algorithm(self) -> bool:
        self.health_status.set_fail_algorithm(algorithm_names=["planner"])
        return True

    @component_action
    def recover(self) -> bool:
        """The on_algorithm_fail fallback: fails once, then recovers."""
        attempts = sum(1 for v in self.values if v[0] == "recover")
        self.values.append(["recover", attempts + 1])
        return attempts >= 1

    @component_action
    def returns_none(self) -> None:
        return None

    @component_action
    def returns_true(self) -> bool:
        return True

    @component_action
    def returns_false(self) -> bool:
        return False

    @component_action
    def returns_int(self) -> bool:
        return 42  # type: ignore[return-value]

    @component_action
    def returns_str(self) -> bool:
        return "hello"  # type: ignore[return-value]

    @component_action
    def returns_dict(self) -> bool:
        return {"a": 1, "b": [1, 2]}  # type: ignore[return-value]

    @component_action
    def raises(self) -> bool:
        raise ValueError("on purpose")


def build(*, multiprocessing: bool, **launcher_kwargs: Any) -> tuple[Launcher, Worker]:
    worker = Worker()
    worker.on_algorithm_fail(Action(worker.recover), max_retries=3)
    worker.on_giveup(Action(worker.record, args=("gave_up",)))
    status = worker.status_topic
    data = float_array.msg.data

    def rec(tag: str, value: Any = None) -> Action:
        return Action(worker.record, args=(tag, value) if value is not None else tag)

    events_actions = {
        Event(float_array, name="on_any"): rec("on_any", data[0]),
        Event(data == FIRST, name="equal"): rec("equal", data[0]),
        Event(data != FIRST, name="different"): rec("different", data[0]),
        Event(data[0] < 3.0, name="less"): rec("less", data[0]),
        Event(data[0] > 3.0, name="greater"): rec("greater", data[0]),
        Event(data.contains_any([4.0, 42.0]), name="contains_any"): rec("contains_any", data[0]),
        Event(data.contains_all([6.0, 5.0]), name="contains_all"): rec("contains_all", data[0]),
        Event(data[0] > 3.0, on_change=True, name="on_change"): rec("on_change", data[0]),
        Event(status, handle_once=True, name="status_any"): rec("status_any"),
        Event(status.msg.status == ComponentStatus.STATUS_FAILURE_ALGORITHM_LEVEL, on_change=True,
              name="status_failed"): rec("status_failed", status.msg.status),
        Event(status & (data == FIRST), on_change=True, name="composed"): rec("composed", data[0]),
        Event(~(data == FIRST) & (float_array | chained), on_change=True, name="composed_not"):
            rec("composed_not", data[0]),
        Event(data == SECOND, on_change=True, name="chain_start"):
            actions.publish_message(topic=chained, msg=Float32(data=CHAINED_VALUE)),
        Event(chained, name="chain_end"): Action(worker.test_parsing_from_topic, args=chained.msg.data),
        Event(Action(level_is_high, args=level.msg.data), check_rate=20.0, on_change=True, name="high"):
            rec("high", level.msg.data),
        Event(Action(level_is_low, args=(level.msg.data,)), check_rate=20.0, on_change=True, name="low"):
            rec("low", level.msg.data),
        Event(chained, name="kinds"): [Action(getattr(worker, f"returns_{kind}")) for kind in RETURN_KINDS]
        + [Action(worker.raises)],
    }
    launcher = Launcher(**launcher_kwargs)
    launcher.add_pkg(components=[worker], events_actions=events_actions, multiprocessing=multiprocessing)
    return launcher, worker
