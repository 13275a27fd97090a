"""The event-state snapshot (`ros_sugar_monitor.event_states`), pure: a dispatcher fed with time passed in.

Each option that holds an event back is named, each leaf's truth and value are shown, and each reason
for UNKNOWN (missing, stale, consumed, no field) is told apart; the Kleene tree agrees with the
dispatcher's own evaluation on every input; the snapshot of an unchanged system is the same text."""

from __future__ import annotations

import itertools
import json
from typing import Any

import pytest
from std_msgs.msg import Float32, String

from ros_sugar.core import Event
from ros_sugar.core.dispatch import EventDispatcher
from ros_sugar.io import Topic
from ros_sugar_monitor.event_states import MAX_VALUE_CHARS, dumps, snapshot

A = Topic(name="/a", msg_type=Float32, data_timeout=1.0)
B = Topic(name="/b", msg_type=Float32, data_timeout=1.0)
S = Topic(name="/s", msg_type=String, data_timeout=None)


def wall(t: float) -> float:
    return 1000.0 + t


def state(d: EventDispatcher, now: float, name: str | None = None) -> dict[str, Any]:
    events = snapshot(d, now, wall)["events"]
    return events[0] if name is None else next(e for e in events if e["name"] == name)


def kinds(s: dict[str, Any]) -> list[str]:
    return [h["kind"] for h in s["holds"]]


def test_missing_data_is_unknown_and_names_the_leaf() -> None:
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low")])
    s = state(d, 0.0)
    assert s["condition"] == "/a.data < 10.0" and s["truth"] is None and s["fired"] == 0 and s["last_fired"] is None
    assert s["tree"]["unknown"] == "missing" and s["tree"]["received"] is None
    assert kinds(s) == ["unknown"] and s["holds"][0]["leaves"] == ["/a.data < 10.0"]
    assert "no message yet" in s["holds"][0]["text"] and not s["firing"]


def test_a_false_leaf_is_named_with_its_value() -> None:
    d = EventDispatcher([Event((A.msg.data < 10.0) & (B.msg.data > 0.0), name="both")])
    d.on_message("/a", Float32(data=42.0), 0.0)
    d.on_message("/b", Float32(data=1.0), 0.1)
    s = state(d, 0.2)
    assert s["truth"] is False and kinds(s) == ["false"]
    assert s["holds"][0]["leaves"] == ["/a.data < 10.0"]  # only the false one: /b's is true
    assert "/a.data < 10.0: false (value 42.0)" in s["holds"][0]["text"]
    left, right = s["tree"]["children"]
    assert (left["value"], left["truth"], right["value"], right["truth"]) == (42.0, False, 1.0, True)
    assert left["received"] == wall(0.0) and left["data_timeout"] == 1.0 and left["field"] == "/a.data"


def test_stale_data_is_unknown_as_stale() -> None:
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low")])
    d.on_message("/a", Float32(data=5.0), 0.0)
    assert state(d, 0.5)["truth"] is True
    s = state(d, 1.5)
    assert s["truth"] is None and s["tree"]["unknown"] == "stale" and s["tree"]["value"] == 5.0
    assert "stale" in s["holds"][0]["text"]


def test_a_consumed_message_is_unknown_until_a_newer_one() -> None:
    d = EventDispatcher([Event((A.msg.data > 0.0) & (B.msg.data > 0.0), name="pair")])
    d.on_message("/a", Float32(data=1.0), 0.0)
    assert len(d.on_message("/b", Float32(data=1.0), 0.1)) == 1
    s = state(d, 0.2)
    assert s["truth"] is None and {c["unknown"] for c in s["tree"]["children"]} == {"consumed"}
    assert s["fired"] == 1 and s["last_fired"] == wall(0.1)
    d.on_message("/a", Float32(data=2.0), 0.3)
    s = state(d, 0.4)
    assert [c.get("unknown") for c in s["tree"]["children"]] == [None, "consumed"]
    assert s["holds"][0]["leaves"] == ["/b.data > 0.0"]


def test_an_index_out_of_range_is_unknown_as_no_field() -> None:
    from std_msgs.msg import Float32MultiArray

    arr = Topic(name="/arr", msg_type=Float32MultiArray, data_timeout=None)
    d = EventDispatcher([Event(arr.msg.data[2] > 0.0, name="third")])
    d.on_message("/arr", Float32MultiArray(data=[1.0]), 0.0)
    s = state(d, 0.1)
    assert s["tree"]["unknown"] == "no_field" and s["truth"] is None and s["tree"]["value"] is None
    assert "the field is absent" in s["holds"][0]["text"]


def test_on_change_waits_for_a_falling_edge() -> None:
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low", on_change=True)])
    assert len(d.on_message("/a", Float32(data=5.0), 0.0)) == 1
    d.on_message("/a", Float32(data=4.0), 0.1)
    s = state(d, 0.2)
    assert s["truth"] is True and kinds(s) == ["on_change"] and "false" in s["holds"][0]["text"]
    d.on_message("/a", Float32(data=50.0), 0.3)
    s = state(d, 0.4)
    assert kinds(s) == ["false"]
    d.on_message("/a", Float32(data=50.0), 0.5)
    assert len(d.on_message("/a", Float32(data=1.0), 0.6)) == 1 and state(d, 0.6)["fired"] == 2


def test_hold_for_says_until_when() -> None:
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low", hold_for=2.0)])
    d.on_message("/a", Float32(data=5.0), 0.0)
    s = state(d, 0.5)
    assert s["truth"] is True and kinds(s) == ["hold_for"] and s["holds"][0]["until"] == wall(2.0)
    assert not s["firing"]


def test_keep_event_delay_says_until_when_then_nothing_holds() -> None:
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low", keep_event_delay=0.5)])
    assert d.on_message("/a", Float32(data=5.0), 0.0)
    s = state(d, 0.2)
    assert kinds(s) == ["keep_event_delay"] and s["holds"][0]["until"] == wall(0.5)
    s = state(d, 0.6)
    assert s["holds"] == [] and s["firing"] and s["truth"] is True


def test_handle_once_spent_is_said_whatever_the_condition() -> None:
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low", handle_once=True)])
    assert d.on_message("/a", Float32(data=5.0), 0.0)
    assert kinds(state(d, 0.1)) == ["handle_once"]
    d.on_message("/a", Float32(data=50.0), 0.2)
    assert kinds(state(d, 0.3)) == ["handle_once", "false"]
    d.reset()
    assert kinds(state(d, 0.3)) == ["false"]


def test_not_and_or_blame_the_leaves_that_decide() -> None:
    d = EventDispatcher([Event(~(A.msg.data > 0.0) | (B.msg.data > 0.0), name="either")])
    d.on_message("/a", Float32(data=1.0), 0.0)
    d.on_message("/b", Float32(data=-1.0), 0.0)
    s = state(d, 0.1)
    assert s["truth"] is False and s["tree"]["logic"] == "or" and s["tree"]["children"][0]["logic"] == "not"
    assert s["holds"][0]["leaves"] == ["/a.data > 0.0", "/b.data > 0.0"]  # an OR: every part holds it


def test_the_tree_agrees_with_the_dispatcher_on_every_input() -> None:
    """Kleene's tables, exhaustively: each of /a, /b missing, stale, false or true, under AND, OR, NOT."""
    conditions = [(A.msg.data > 0.0) & (B.msg.data > 0.0), (A.msg.data > 0.0) | (B.msg.data > 0.0),
                  ~((A.msg.data > 0.0) & ~(B.msg.data > 0.0))]
    values: list[tuple[float, float] | None] = [None, (1.0, -5.0), (-1.0, 0.0), (1.0, 0.0)]  # (value, received)
    for condition, va, vb in itertools.product(conditions, values, values):
        d = EventDispatcher([Event(condition, name="c")])
        cache: Any = d.cache
        for name, v in (("/a", va), ("/b", vb)):
            if v is not None:
                cache.put(name, Float32(data=v[0]), v[1])
        s = state(d, 0.0)
        assert s["truth"] is condition.truth(cache, 0.0), (condition, va, vb, s["tree"])
        assert (s["truth"] is True) == (s["holds"] == []), s
        for leaf in s["holds"][0]["leaves"] if s["holds"] else []:
            assert leaf in ("/a.data > 0.0", "/b.data > 0.0")


def test_values_too_long_are_described_and_on_any_leaves_name_the_type() -> None:
    d = EventDispatcher([Event(S.msg.data == "x", name="text"), Event(S, name="any")])
    d.on_message("/s", String(data="y" * (MAX_VALUE_CHARS + 10)), 0.0)
    assert state(d, 0.1, "text")["tree"]["value"] == {"$value": "str", "chars": MAX_VALUE_CHARS + 12}
    on_any = state(d, 0.1, "any")
    assert on_any["tree"]["value"] == {"$msg": "std_msgs/msg/String"} and on_any["truth"] is True


def test_an_unchanged_system_gives_the_same_text_and_a_change_another() -> None:
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low")])
    d.on_message("/a", Float32(data=50.0), 0.0)
    one, two = dumps(snapshot(d, 0.1, wall)), dumps(snapshot(d, 0.6, wall))
    assert one == two
    d.on_message("/a", Float32(data=5.0), 0.7)
    assert dumps(snapshot(d, 0.8, wall)) != one


def test_a_polled_event_is_listed_without_a_tree() -> None:
    polled = Event(lambda: True, check_rate=2.0, name="poll")
    d = EventDispatcher([])
    (s,) = snapshot(d, 0.0, wall, polled=[polled])["events"]
    assert s["polled"] and s["tree"] is None and kinds(s) == ["polled"]


def test_dumps_stays_under_its_bound() -> None:
    events = [Event(Topic(name=f"/t{i}", msg_type=Float32).msg.data > float(i), name=f"e{i}") for i in range(200)]
    d = EventDispatcher(events)
    text = dumps(snapshot(d, 0.0, wall), max_bytes=20_000)
    data = json.loads(text)
    assert len(text) <= 20_000 and data["left_out"] == 200 - len(data["events"]) > 0


@pytest.mark.parametrize("delay", [0.0, 0.3])
def test_holds_empty_exactly_when_the_next_evaluation_fires(delay: float) -> None:
    """`firing` (nothing holds it back) agrees with the dispatcher: a message with the same value fires."""
    d = EventDispatcher([Event(A.msg.data < 10.0, name="low", keep_event_delay=delay)])
    t = 0.0
    for v in [50.0, 5.0, 5.0, 50.0, 5.0, 5.0]:
        t += 0.2
        d.on_message("/a", Float32(data=v), t)
        predicted = state(d, t + 0.1)["firing"]
        assert bool(d.on_message("/a", Float32(data=v), t + 0.1)) == predicted, (v, t)
        t += 0.1


def test_the_monitor_publishes_a_snapshot_only_when_it_changed(ros_context: Any) -> None:
    """The Monitor's hook: a snapshot on sugar/event_states (durable: a reader that joins late gets the latest),
    none more while nothing changes, a new one once a message changes a leaf."""
    from rclpy.node import Node
    from std_msgs.msg import String as StringMsg

    from ros_sugar.core import Action
    from ros_sugar.testing import Spinning, wait_for
    from ros_sugar_monitor import Monitor
    from ros_sugar_monitor.event_states import EVENT_STATES_QOS, EVENT_STATES_TOPIC

    def noted() -> bool:
        return True

    topic = Topic(name="/es_level", msg_type=Float32, data_timeout=None)
    monitor = Monitor("es_monitor", events_actions={Event(topic.msg.data < 5.0, name="es_low"): Action(noted)})
    monitor.init_node(context=ros_context)
    source = Node("es_source", context=ros_context)
    pub = source.create_publisher(Float32, "/es_level", 10)
    hook = monitor._event_states
    try:
        with Spinning(ros_context, monitor, source):
            wait_for(lambda: hook.published >= 1, 10.0, what="the first snapshot")
            reader = Node("es_reader", context=ros_context)
            heard: list[Any] = []
            reader.create_subscription(StringMsg, EVENT_STATES_TOPIC, heard.append, EVENT_STATES_QOS)
            with Spinning(ros_context, reader):
                first = wait_for(lambda: heard[-1] if heard else None, 10.0, what="the latest snapshot, joining late")
                data = json.loads(first.data)
                assert data["monitor"] == "es_monitor" and data["events"][0]["holds"][0]["kind"] == "unknown"
                count = hook.published
                hook.tick()
                hook.tick()
                assert hook.published == count  # nothing changed: nothing published
                wait_for(lambda: pub.get_subscription_count() > 0, 10.0, what="the monitor on /es_level")
                pub.publish(Float32(data=9.0))
                wait_for(lambda: hook.published > count, 10.0, what="a snapshot after the change")
                wait_for(lambda: '"kind":"false"' in heard[-1].data, 10.0, what="the leaf false")
            reader.destroy_node()
    finally:
        monitor.destroy_node()
        source.destroy_node()


def test_a_published_snapshot_s_times_become_wall_times() -> None:
    from ros_sugar_monitor.event_states import to_wall_times

    d = EventDispatcher([Event((A.msg.data < 10.0) | (B.msg.data > 0.0), name="either", keep_event_delay=5.0)])
    assert d.on_message("/b", Float32(data=1.0), 1.0)
    assert not d.on_message("/a", Float32(data=5.0), 1.5)  # within keep_event_delay
    published = {**snapshot(d, 1.6, lambda t: t), "now": 1.6, "wall": 1000.0}  # (fresh: data_timeout 1 s)
    e = to_wall_times(published)["events"][0]
    assert e["last_fired"] == 999.4 and e["holds"][0]["until"] == 1004.4
    assert [c["received"] for c in e["tree"]["children"]] == [999.9, 999.4]
    assert to_wall_times({"events": []}) == {"events": []}  # without stamps: as it is
