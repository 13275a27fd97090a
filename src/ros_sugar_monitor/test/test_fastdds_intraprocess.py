"""Fast DDS's intra-process delivery is off wherever Sugar puts several participants in one process (the
threaded Launcher, a test session): it deadlocks entity creation against discovery (`ros_sugar.core.fastdds`)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from ros_sugar.core.fastdds import PROFILE_ENV, PROFILE_XML, disable_intraprocess_delivery
from ros_sugar_monitor.launcher import Launcher
from ros_sugar_monitor.processes import ProcessSupervisor


def test_the_test_session_and_a_launcher_turn_it_off(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in PROFILE_ENV:  # set by this session's fixture already
        assert Path(os.environ[name]).read_text() == PROFILE_XML
        monkeypatch.delenv(name)
    Launcher()
    assert all(Path(os.environ[name]).read_text() == PROFILE_XML for name in PROFILE_ENV)


def test_a_profile_the_user_set_is_kept(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    own = tmp_path / "mine.xml"
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", str(own))
    monkeypatch.delenv("FASTDDS_DEFAULT_PROFILES_FILE", raising=False)
    assert disable_intraprocess_delivery() is None
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(own)


_TWO_CONTEXTS = """
import threading, time
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
a, b = Context(), Context()
rclpy.init(context=a)
rclpy.init(context=b)
sender, receiver = Node("ip_sender", context=a), Node("ip_receiver", context=b)
got = threading.Event()
receiver.create_subscription(String, "ip_check", lambda _m: got.set(), 10)
pub = sender.create_publisher(String, "ip_check", 10)
executor = SingleThreadedExecutor(context=b)
executor.add_node(receiver)
threading.Thread(target=executor.spin, daemon=True).start()
deadline = time.monotonic() + 10.0
while not got.is_set() and time.monotonic() < deadline:
    pub.publish(String(data="x"))
    got.wait(0.05)
print("delivered" if got.is_set() else "not delivered", flush=True)
import os
os._exit(0)
"""


def test_two_contexts_of_one_process_still_talk_without_it(processes: ProcessSupervisor) -> None:
    """The profile is read by a real process (a malformed one would fail its participant) and the
    participants of one process reach each other through the transports instead."""
    proc = processes.start([sys.executable, "-c", _TWO_CONTEXTS])
    assert proc.wait(timeout=30.0) == 0, proc.output()
    assert "delivered" in proc.output().splitlines(), proc.output()


def test_the_profile_makes_every_participant_announce_itself_20_times_at_start() -> None:
    """Fast DDS's 5 initial announcements left a component's get_state unanswered for 3 s at bring-up (its reply
    dropped until the next announcement): every participant of a Sugar process sends 20, 0.1 s apart."""
    import xml.etree.ElementTree as ET

    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.fromstring(PROFILE_XML.split("?>", 1)[1])
    participant = root.find("f:profiles/f:participant", ns)
    assert participant is not None and participant.get("is_default_profile") == "true"
    announcements = participant.find("f:rtps/f:builtin/f:discovery_config/f:initialAnnouncements", ns)
    assert announcements is not None
    assert announcements.findtext("f:count", namespaces=ns) == "20"
    assert announcements.findtext("f:period/f:nanosec", namespaces=ns) == "100000000"
