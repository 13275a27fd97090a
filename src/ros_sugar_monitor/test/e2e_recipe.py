"""The issue-8 recipe, importable by every process of the end-to-end tests (this directory on PYTHONPATH).

`build(multiprocessing=...)` returns the issue's recipe as written (battery and navigator, ``low_battery``
-> ``alarm`` + ``navigator.stop`` (the robot command), ``empty`` -> the lifecycle stop), plus the events
the tests need to see every pattern: AND/OR over two topics, handle_once, staleness, a raising and a
hanging action, a ping for latency. Effects are observable from outside the processes: `alarm` appends
one JSON line per call to the file ``$SUGAR_E2E_ALARMS``; the navigator publishes a Twist on ``/e2e/cmd_vel``
when it stops the robot and answers ``recorded``/``pid``/``stops`` through execute_method.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import jsonl_notes
from geometry_msgs.msg import Twist
from probed_component import Probed

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import BaseComponentConfig
from ros_sugar.io import Topic
from ros_sugar.utils import component_action
from ros_sugar_monitor import Launcher

ALARMS_ENV = "SUGAR_E2E_ALARMS"
_FOREVER = threading.Event()  # never set

battery_topic = Topic(name="/e2e/battery", msg_type="std_msgs/msg/Float32", data_timeout=None)
obstacle_topic = Topic(name="/e2e/obstacle", msg_type="std_msgs/msg/Float32", data_timeout=0.5)
trigger_topic = Topic(name="/e2e/trigger", msg_type="std_msgs/msg/Int32", data_timeout=None)
ping_topic = Topic(name="/e2e/ping", msg_type="std_msgs/msg/Float32", data_timeout=None)
cmd_topic = Topic(name="/e2e/cmd_vel", msg_type="geometry_msgs/msg/Twist")


def alarm(level: float) -> bool:
    """The recipe's plain function: records (in the file named by $SUGAR_E2E_ALARMS) the value it got, and where."""
    jsonl_notes.append(ALARMS_ENV, {"level": level})
    return True


def boom() -> bool:
    raise RuntimeError("boom")


def hang() -> bool:
    _FOREVER.wait()
    return True


alarms = jsonl_notes.read  # what `alarm` recorded in a file so far


class Battery(BaseComponent):
    """The seed's battery: its level is published by the test (it owns no event)."""

    def _execution_step(self) -> None:
        self.health_status.set_healthy()


class Navigator(Probed):
    """The seed's Navigator: its own `stop` stops the robot (a Twist of zeros), not the lifecycle."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        kwargs.setdefault("outputs", [cmd_topic])
        super().__init__(name, **kwargs)
        self.stopped = 0
        self._slow_deactivate, self._slow_deactivate_on = threading.Event(), False  # never set: a timed wait
        self.values: list[list[Any]] = []  # [tag, value, monotonic time of the call]

    @component_action
    def stop(self) -> bool:
        """Stop the robot."""
        self.stopped += 1
        publisher = self.publishers_dict.get(cmd_topic.name)
        if publisher is not None:
            publisher.publish(Twist())
        return True

    @component_action
    def record(self, tag: str, value: float) -> bool:
        self.values.append([tag, value, time.monotonic()])
        return True

    @component_action
    def recorded(self) -> bool:
        return self.values  # type: ignore[return-value]  # any JSON value is an answer

    @component_action
    def stops(self) -> bool:
        return self.stopped  # type: ignore[return-value]

    def on_deactivate(self, state: Any) -> Any:
        self._slow_deactivate.wait(0.3 if self._slow_deactivate_on else 0.0)  # a transition that takes a while
        return super().on_deactivate(state)

    @component_action
    def slow_transitions(self) -> bool:
        """From now on a deactivate (so a restart) takes 0.3 s."""
        self._slow_deactivate_on = True
        return True



def build(*, multiprocessing: bool, config: BaseComponentConfig | None = None,
          **launcher_kwargs: Any) -> tuple[Launcher, dict[str, Event]]:
    """The issue's recipe as written, and the extra events of the tests, on a new Launcher."""
    battery = Battery("battery", config=config)
    navigator = Navigator("navigator", config=config)
    low_battery = Event(battery_topic.msg.data < 20.0, on_change=True, name="low_battery")
    empty = Event(battery_topic.msg.data < 1.0, on_change=True, name="empty")

    launcher = Launcher(**launcher_kwargs)
    launcher.add_pkg(components=[battery, navigator], multiprocessing=multiprocessing,
                     events_actions={low_battery: [Action(alarm, args=(battery_topic.msg.data,)),
                                                   Action(navigator.stop)],
                                     empty: actions.stop(component=navigator)})
    launcher.on_process_fail(max_retries=3)

    both = Event((battery_topic.msg.data < 20.0) & (obstacle_topic.msg.data < 1.0), on_change=True, name="both")
    either = Event((battery_topic.msg.data > 95.0) | (obstacle_topic.msg.data > 9.0), on_change=True,
                   name="either")
    once = Event(trigger_topic.msg.data == 7, handle_once=True, name="once")
    raising = Event(trigger_topic.msg.data == 1, name="raising")
    hanging = Event(trigger_topic.msg.data == 2, name="hanging")
    ping = Event(ping_topic.msg.data >= 0.0, name="ping")  # every message
    respawn_asked = Event(trigger_topic.msg.data == 5, name="respawn_asked")
    finish = Event(trigger_topic.msg.data == 9, name="finish")
    launcher.on(both, Action(navigator.record, kwargs={"tag": "both", "value": obstacle_topic.msg.data}))
    launcher.on(either, Action(navigator.record, kwargs={"tag": "either", "value": battery_topic.msg.data}))
    launcher.on(once, Action(navigator.record, kwargs={"tag": "once", "value": 7.0}))
    launcher.on(raising, [Action(boom), Action(navigator.record, kwargs={"tag": "after_boom", "value": 1.0})])
    launcher.on(hanging, Action(hang))
    launcher.on(ping, Action(navigator.record, args=("ping", ping_topic.msg.data)))
    launcher.on(respawn_asked, actions.respawn(component=navigator))
    launcher.on(finish, actions.shutdown_all(reason="trigger 9"))
    events = {e.name: e for e in (low_battery, empty, both, either, once, raising, hanging, ping, respawn_asked,
                                  finish)}
    return launcher, events


def main() -> None:
    """The recipe as a script: multi-process, `bringup()` until SIGINT."""
    launcher, _ = build(multiprocessing=True)
    launcher.bringup()


if __name__ == "__main__":
    main()
