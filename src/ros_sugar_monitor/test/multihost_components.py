"""The two-host recipe of test_multihost.py: its components and functions, importable by every process of it
(this directory on the PYTHONPATH of the driver, of the agent, and so of their children).

`ticker` (host A, the Launcher's) publishes ``/mh/tick``; `arm` (host ``arm_pc``) publishes ``/mh/count``. Event
``heard_count`` (a count from the other host) runs `heard` in the Monitor; event ``tick`` runs ``arm.wave`` (a
method of the remote component). Effects are lines in the file named by ``$SUGAR_MH_NOTES``, each with the pid,
the network namespace of the process that wrote it, and the wall time.
"""

from __future__ import annotations

import os
import time
from typing import Any

import jsonl_notes
from std_msgs.msg import Int32

from ros_sugar.core import Action, Event
from ros_sugar.core.base_component import BaseComponent
from ros_sugar.core.config import BaseComponentConfig
from ros_sugar.io import Topic
from ros_sugar.utils import component_action

NOTES_ENV = "SUGAR_MH_NOTES"
HOST = "arm_pc"
count_topic = Topic(name="/mh/count", msg_type="std_msgs/msg/Int32", data_timeout=None)
tick_topic = Topic(name="/mh/tick", msg_type="std_msgs/msg/Int32", data_timeout=None)
ARM_CONFIG = BaseComponentConfig(loop_rate=5.0, heartbeat_timeout=1.0, monitor_timeout=1.5, safe_state="safe",
                                 safe_state_exit="resume")


def note(**record: Any) -> None:
    jsonl_notes.append(NOTES_ENV, {**record, "netns": os.readlink("/proc/self/ns/net"), "t": time.time()})


def heard(value: int) -> bool:
    """The Monitor's function: a count published on the other host reached it."""
    note(heard=value)
    return True


class Counter(BaseComponent):
    """Publishes 1, 2, 3, ... on its outputs at its loop rate."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.n = 0

    def _execution_step(self) -> None:
        self.n += 1
        for publisher in self.publishers_dict.values():
            publisher.publish(Int32(data=self.n))

    def on_activate(self, state: Any) -> Any:
        note(activated=self.component_name)
        return super().on_activate(state)

    @component_action
    def wave(self, n: int) -> bool:
        note(wave=n)
        return True

    @component_action
    def safe(self) -> bool:
        note(safe=True)
        return True

    @component_action
    def resume(self) -> bool:
        note(safe=False)
        return True


def build(host_timeout: float = 3.0, *, one_host: bool = False) -> Any:
    """The two-host recipe (`one_host`: the same, all on this host: bench/multihost.py's baseline)."""
    from ros_sugar_monitor import Launcher

    ticker = Counter("ticker", outputs=[tick_topic], config=BaseComponentConfig(loop_rate=2.0))
    arm = Counter("arm", outputs=[count_topic], config=ARM_CONFIG)
    launcher = Launcher(host_timeout=host_timeout)
    launcher.add_pkg(components=[ticker], multiprocessing=True, events_actions={
        Event(count_topic.msg.data >= 0, name="heard_count"): Action(heard, args=(count_topic.msg.data,)),
        Event(tick_topic.msg.data >= 0, name="tick"): Action(arm.wave, args=(tick_topic.msg.data,))})
    launcher.add_pkg(components=[arm], multiprocessing=True, host=None if one_host else HOST)
    launcher.on_process_fail(max_retries=5)
    return launcher
