"""A recipe written once and run in a namespace (`build(namespace=...)`), importable by every process of the
namespace tests (this directory on PYTHONPATH).

One component, ``worker``; one relative topic, ``trigger`` (``/<namespace>/trigger``), whose value picks the
action: 1 a component method, 2 a plain function, 3/4/5 the lifecycle built-ins stop/start/restart, 6
``respawn``, 9 ``shutdown_all``. The worker can hang its next step (``hang_next_step``), for the health
policy's restart (and, multi-process, respawn). `note` appends one JSON line per call to ``$SUGAR_NS_NOTES``.
"""

from __future__ import annotations

from typing import Any

import jsonl_notes
from probed_component import Probed

from ros_sugar import actions
from ros_sugar.core import Action, Event
from ros_sugar.core.config import Backoff, BaseComponentConfig
from ros_sugar.io import Topic
from ros_sugar.utils import component_action
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.health import RestartPolicy

NOTES_ENV = "SUGAR_NS_NOTES"
trigger = Topic(name="trigger", msg_type="std_msgs/msg/Int32", data_timeout=None)  # relative: in the namespace
CONFIG = BaseComponentConfig(step_timeout=0.3, heartbeat_timeout=1.0)
POLICY = RestartPolicy(start_grace=10.0, failure_timeout=0.5, lifecycle_deadline=2.0, respawn_deadline=15.0,
                       max_retries=3, backoff=Backoff(initial=0.2, factor=1.0, max_delay=0.2), stable_after=5.0)


def note(value: int) -> bool:
    """The recipe's plain function: one line in $SUGAR_NS_NOTES (the value, and the process that ran it)."""
    jsonl_notes.append(NOTES_ENV, {"value": value})
    return True


notes = jsonl_notes.read


class Worker(Probed):
    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.tags: list[str] = []

    @component_action
    def record(self, tag: str) -> bool:
        self.tags.append(tag)
        return True

    @component_action
    def recorded(self) -> bool:
        return self.tags  # type: ignore[return-value]  # any JSON value is an answer


def build(namespace: str, *, multiprocessing: bool, **launcher_kwargs: Any) -> tuple[Launcher, Worker]:
    worker = Worker("worker", config=CONFIG)
    value = trigger.msg.data
    launcher = Launcher(namespace=namespace, health_policy=POLICY, **launcher_kwargs)
    launcher.add_pkg(components=[worker], multiprocessing=multiprocessing, events_actions={
        Event(value == 1, name="method"): Action(worker.record, kwargs={"tag": "method"}),
        Event(value == 2, name="function"): Action(note, args=(value,)),
        Event(value == 3, name="stop"): actions.stop(component=worker),
        Event(value == 4, name="start"): actions.start(component=worker),
        Event(value == 5, name="restart"): actions.restart(component=worker),
        Event(value == 6, name="respawn"): actions.respawn(component=worker),
        Event(value == 9, name="finish"): actions.shutdown_all(reason=f"{namespace} is done")})
    launcher.on_process_fail(max_retries=5, backoff=Backoff(initial=0.2, factor=1.0, max_delay=0.2),
                             stable_after=600.0)
    return launcher, worker
