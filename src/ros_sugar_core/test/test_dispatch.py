"""EventDispatcher on a fake clock: options, wakes, staleness, multi-topic events, snapshots."""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from typing import Any

import pytest
from std_msgs.msg import Float32 as RosFloat32

from ros_sugar.core import Condition, Event
from ros_sugar.core.dispatch import EventDispatcher, Firing
from ros_sugar.errors import InvalidCondition
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32, Int32

BATTERY = Topic(name="/battery", msg_type=Float32, data_timeout=1.0)
TEMP = Topic(name="/temp", msg_type=Float32, data_timeout=1.0)


def msg(value: float) -> RosFloat32:
    return RosFloat32(data=value)


def feed(d: EventDispatcher, steps: list[tuple[float, str, float]]) -> list[Firing]:
    """(time, topic, value) messages, in order; every firing."""
    out: list[Firing] = []
    for now, topic, value in steps:
        out += d.on_message(topic, msg(value), now)
    return out


def times(firings: list[Firing]) -> list[float]:
    return [f.now for f in firings]


def tick_all(d: EventDispatcher, until: float) -> list[Firing]:
    """Tick at every wake time up to `until`, as a Monitor's timer would."""
    out: list[Firing] = []
    while (at := d.wake_at()) is not None and at <= until:
        out += d.on_tick(at)
    return out


# --- options --------------------------------------------------------------------------------

def test_level_triggered_fires_on_every_true_message() -> None:
    """Without options each TRUE evaluation fires; FALSE never does, and no wake is asked for."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, name="low")])
    fired = feed(d, [(0.0, "/battery", 5), (0.1, "/battery", 6), (0.2, "/battery", 50), (0.3, "/battery", 7)])
    assert times(fired) == [0.0, 0.1, 0.3]
    assert d.wake_at() is None


def test_on_change_fires_once_per_edge() -> None:
    """on_change: one firing per transition into TRUE; TRUE at the first message fires."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, on_change=True)])
    values = [5, 6, 7, 50, 60, 4, 3, 40, 2]
    fired = feed(d, [(i * 0.1, "/battery", v) for i, v in enumerate(values)])
    assert [f.data["/battery"].data for f in fired] == [5, 4, 2]


def test_handle_once_fires_once_until_reset() -> None:
    """handle_once: once per bringup; reset() re-arms it."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, handle_once=True)])
    assert times(feed(d, [(0.0, "/battery", 5), (0.1, "/battery", 50), (0.2, "/battery", 5)])) == [0.0]
    assert d.wake_at() is None
    d.reset()
    assert times(feed(d, [(0.3, "/battery", 5), (0.4, "/battery", 5)])) == [0.3]


def test_handle_once_spent_asks_for_no_wake() -> None:
    """A spent handle_once event with on_change and hold asks for no re-evaluation."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, handle_once=True, on_change=True, hold_for=0.5)])
    feed(d, [(0.0, "/battery", 5)])
    assert d.wake_at() == 0.5
    assert times(d.on_tick(0.5)) == [0.5]
    feed(d, [(0.6, "/battery", 5)])
    assert d.wake_at() is None


def test_keep_event_delay_fires_again_when_the_delay_ends_if_still_true() -> None:
    """Level-triggered + keep_event_delay=1: a TRUE suppressed inside the delay fires when it ends."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, keep_event_delay=1.0)])
    fired = feed(d, [(0.0, "/battery", 5), (0.3, "/battery", 6)])
    assert times(fired) == [0.0]
    assert d.wake_at() == 1.0
    late = d.on_tick(1.0)
    assert times(late) == [1.0] and late[0].topic is None
    assert late[0].data["/battery"].data == 6  # the data cached when it fired
    assert d.wake_at() is None  # nothing suppressed since: no further wake


def test_keep_event_delay_no_wake_when_false_or_no_message_inside_the_delay() -> None:
    """The delay ends silently when nothing TRUE was suppressed, or the last evaluation was FALSE."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, keep_event_delay=1.0)])
    feed(d, [(0.0, "/battery", 5)])
    assert d.wake_at() is None
    feed(d, [(0.2, "/battery", 5), (0.4, "/battery", 50)])
    assert d.wake_at() is None
    assert times(feed(d, [(1.1, "/battery", 5)])) == [1.1]


def test_keep_event_delay_steady_true_fires_once_per_delay() -> None:
    """TRUE at 8 Hz with keep_event_delay=1 fires at 0, 1, 2, 3: when the delay ends, not at the next message."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, keep_event_delay=1.0)])
    fired: list[Firing] = []
    for k in range(27):
        now = k * 0.125 + 0.0625  # exact in binary
        fired += tick_all(d, now)
        fired += d.on_message("/battery", msg(5), now)
    assert times(fired) == [0.0625, 1.0625, 2.0625, 3.0625]
    assert [f.topic for f in fired] == ["/battery", None, None, None]


def test_keep_event_delay_stale_at_the_end_does_not_fire() -> None:
    """Data stale when the delay ends: UNKNOWN, no firing."""
    topic = Topic(name="/battery", msg_type=Float32, data_timeout=0.5)
    d = EventDispatcher([Event(topic.msg.data < 10, keep_event_delay=2.0)])
    feed(d, [(0.0, "/battery", 5), (0.1, "/battery", 5)])
    assert d.wake_at() == 2.0
    assert d.on_tick(2.0) == []
    assert d.wake_at() is None


def test_keep_event_delay_with_on_change_drops_an_edge_inside_the_delay() -> None:
    """on_change + keep_event_delay: an edge inside the delay is dropped, and no wake is asked for it."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, on_change=True, keep_event_delay=2.0)])
    fired = feed(d, [(0.0, "/battery", 5), (0.3, "/battery", 50), (0.6, "/battery", 5)])
    assert times(fired) == [0.0]
    assert d.wake_at() is not None and d.wake_at() == pytest.approx(1.6)  # only the staleness of 0.6's data
    assert d.on_tick(3.0) == []


def test_hold_for_fires_on_tick_without_a_new_message() -> None:
    """hold_for=1: TRUE at 0 asks for a wake at 1, where it fires with the data that held."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, hold_for=1.0, on_change=True)])
    assert feed(d, [(0.0, "/battery", 5), (0.5, "/battery", 6)]) == []
    assert d.wake_at() == 1.0
    assert d.on_tick(0.99) == []
    fired = d.on_tick(1.0)
    assert times(fired) == [1.0] and fired[0].data["/battery"].data == 6 and fired[0].topic is None
    assert d.on_tick(1.2) == []


def test_hold_for_broken_by_false() -> None:
    """A FALSE message inside the hold cancels it: the tick finds nothing due."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, hold_for=1.0)])
    feed(d, [(0.0, "/battery", 5), (0.5, "/battery", 50)])
    assert d.wake_at() is None
    assert d.on_tick(2.0) == []


def test_hold_for_level_triggered_fires_on_each_message_once_held() -> None:
    """Level-triggered + hold: the tick fires once the hold completes, then each TRUE message fires."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, hold_for=0.5)])
    feed(d, [(0.0, "/battery", 5)])
    assert times(tick_all(d, 0.5)) == [0.5]
    assert times(feed(d, [(0.75, "/battery", 5), (1.5, "/battery", 5)])) == [0.75, 1.5]


def test_hold_for_broken_by_a_data_gap() -> None:
    """Data stale inside the hold (a gap) breaks it, even though the next message is TRUE again."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, hold_for=3.0)])
    feed(d, [(0.0, "/battery", 5)])
    fired = tick_all(d, 2.0)  # the staleness wake just after 1.0
    assert fired == []
    assert feed(d, [(2.0, "/battery", 5)]) == []  # a new hold from 2.0: not complete at 3.0
    assert times(tick_all(d, 6.0)) == []  # and the data went stale just after 3.0: broken again
    assert d.wake_at() is None
    feed(d, [(10.0, "/battery", 5), (10.9, "/battery", 5), (11.8, "/battery", 5), (12.7, "/battery", 5)])
    assert times(tick_all(d, 13.0)) == [13.0]


# --- staleness ------------------------------------------------------------------------------

def test_stale_data_never_fires() -> None:
    """A wake or a message on another topic evaluates stale data as UNKNOWN: no firing."""
    both = Event((BATTERY.msg.data < 10) | (TEMP.msg.data > 100), name="either")
    d = EventDispatcher([both])
    assert times(feed(d, [(0.0, "/battery", 5)])) == [0.0]
    assert feed(d, [(2.0, "/temp", 20)]) == []  # battery's 5 is stale at 2.0: FALSE | UNKNOWN


def test_staleness_breaks_an_on_change_edge() -> None:
    """on_change: TRUE, data stale (UNKNOWN), then TRUE again is a new edge and fires again."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, on_change=True)])
    assert times(feed(d, [(0.0, "/battery", 5), (0.5, "/battery", 5)])) == [0.0]
    stale_at = d.wake_at()
    assert stale_at is not None and 1.5 < stale_at < 1.5 + 1e-9
    assert d.on_tick(stale_at) == []
    assert times(feed(d, [(3.0, "/battery", 5)])) == [3.0]


def test_fresh_data_keeps_an_on_change_edge() -> None:
    """Messages within data_timeout keep the episode: no second firing."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, on_change=True)])
    fired: list[Firing] = []
    for k in range(50):
        fired += tick_all(d, k * 0.5)
        fired += d.on_message("/battery", msg(5), k * 0.5)
    assert times(fired) == [0.0]


def test_a_late_message_sees_the_gap_without_a_tick() -> None:
    """on_message first processes the wakes due before it: a gap breaks the edge even if nobody ticked."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, on_change=True)])
    feed(d, [(0.0, "/battery", 5)])
    assert times(feed(d, [(5.0, "/battery", 5)])) == [5.0]


def test_wakes_are_evaluated_at_their_own_time() -> None:
    """A late tick evaluates each wake at its wake time: hold completes at 1.0 though ticked at 4.0."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, hold_for=0.5, on_change=True)])
    feed(d, [(0.5, "/battery", 5)])
    fired = d.on_tick(4.0)
    assert times(fired) == [1.0]
    assert d.wake_at() is None  # the staleness wake (1.5) was processed in the same tick


def test_due_wakes_of_other_events_come_first_in_on_message() -> None:
    """A message after another event's wake time returns that firing first, at its own time."""
    held = Event(TEMP.msg.data > 50, hold_for=1.0, name="hot")
    low = Event(BATTERY.msg.data < 10, name="low")
    d = EventDispatcher([held, low])
    feed(d, [(0.0, "/temp", 60), (0.5, "/temp", 60)])
    fired = d.on_message("/battery", msg(5), 1.2)
    assert [(f.event.name, f.now) for f in fired] == [("hot", 1.0), ("low", 1.2)]


@pytest.mark.parametrize("seed", range(5))
def test_wake_times_are_exact(seed: int) -> None:
    """At wake_at() the re-evaluation always makes progress (rounding included): no spinning."""
    rng = random.Random(seed)
    for _ in range(200):
        timeout = rng.uniform(0.01, 3.0)
        topic = Topic(name="/battery", msg_type=Float32, data_timeout=timeout)
        event = Event(topic.msg.data < 10, on_change=rng.random() < 0.5,
                      hold_for=rng.choice([0.0, rng.uniform(0.01, 2)]),
                      keep_event_delay=rng.choice([0.0, rng.uniform(0.01, 2)]))
        d = EventDispatcher([event])
        now = rng.uniform(0, 1e6)
        for _ in range(5):
            now += rng.uniform(0, 0.2)
            d.on_message("/battery", msg(5), now)
        for _ in range(10):
            at = d.wake_at()
            if at is None:
                break
            assert at > now
            d.on_tick(at)
            assert d.wake_at() is None or d.wake_at() > at  # type: ignore[operator]
            now = at
        else:
            pytest.fail(f"{event!r} still asks for wakes after 10 ticks without messages")


# --- several topics -------------------------------------------------------------------------

def test_and_across_two_topics() -> None:
    """AND over two topics: a message on either re-evaluates; fires only when both hold."""
    event = Event((BATTERY.msg.data < 10) & (TEMP.msg.data > 50), on_change=True, name="low_and_hot")
    d = EventDispatcher([event])
    assert feed(d, [(0.0, "/battery", 5)]) == []  # temp unknown
    assert feed(d, [(0.1, "/temp", 20)]) == []
    fired = feed(d, [(0.2, "/temp", 60)])
    assert times(fired) == [0.2] and fired[0].topic == "/temp"
    assert {k: v.data for k, v in fired[0].data.items()} == {"/battery": 5, "/temp": 60}
    assert feed(d, [(0.3, "/battery", 50), (0.4, "/battery", 5)])[0].topic == "/battery"


def test_or_across_two_topics() -> None:
    """OR over two topics: either side fires it; a topic never heard is absent from the snapshot."""
    event = Event((BATTERY.msg.data < 10) | (TEMP.msg.data > 50), name="low_or_hot")
    d = EventDispatcher([event])
    fired = feed(d, [(0.0, "/temp", 60)])
    assert times(fired) == [0.0] and set(fired[0].data) == {"/temp"}
    assert times(feed(d, [(0.1, "/temp", 20), (0.2, "/battery", 5)])) == [0.2]


def test_on_any_over_two_topics() -> None:
    """Event([a, b]) fires on a message once both have fresh data it has not fired on (a firing consumes)."""
    d = EventDispatcher([Event([BATTERY, TEMP], name="both_alive")])
    assert feed(d, [(0.0, "/battery", 1)]) == []
    assert times(feed(d, [(0.5, "/temp", 1), (0.6, "/battery", 1), (0.7, "/temp", 1)])) == [0.5, 0.7]
    assert feed(d, [(2.0, "/battery", 1)]) == []  # temp stale


def test_events_of_other_topics_are_not_evaluated(monkeypatch: pytest.MonkeyPatch) -> None:
    """A message evaluates only the events reading its topic (a spy on Condition.truth proves it)."""
    evaluated: list[Condition] = []
    original = Condition.truth

    def spy(self: Condition, cache: Mapping[str, Any], now: float | None = None) -> bool | None:
        evaluated.append(self)
        return original(self, cache, now)

    monkeypatch.setattr(Condition, "truth", spy)
    others = [Event(Topic(name=f"/other_{i}", msg_type=Float32).msg.data > 0, name=f"other_{i}") for i in range(50)]
    low = Event(BATTERY.msg.data < 10, name="low")
    d = EventDispatcher([*others, low])
    assert times(d.on_message("/battery", msg(5), 0.0)) == [0.0]
    assert evaluated == [low.condition]
    evaluated.clear()
    assert d.on_message("/nobody_reads_this", msg(5), 0.1) == []
    assert evaluated == [] and "/nobody_reads_this" not in d.cache
    assert (d.messages, d.evaluations, d.firings) == (1, 1, 1)


# --- snapshots ------------------------------------------------------------------------------

def test_snapshot_is_the_triggering_message() -> None:
    """The firing keeps the message that made it fire, even after the cache is overwritten."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, name="low")])
    first = msg(5)
    (firing,) = d.on_message("/battery", first, 0.0)
    d.on_message("/battery", msg(50), 0.1)
    assert firing.data["/battery"] is first and d.cache["/battery"].data == 50
    assert dict(firing.values) == {"/battery.data": 5.0}
    assert firing.event.name == "low" and firing.now == 0.0 and firing.topic == "/battery"
    with pytest.raises(TypeError):
        firing.data["/battery"] = msg(1)  # type: ignore[index]


def test_burst_1khz_alternating_every_edge_fired_once() -> None:
    """1 kHz of alternating values for 2 s: on_change fires on exactly every rising edge, with its message."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, on_change=True, name="edge"),
                         Event(BATTERY.msg.data >= 10, on_change=True, name="falling")])
    sent = []
    fired: list[Firing] = []
    for k in range(2000):
        now = k / 1000
        fired += tick_all(d, now)
        m = msg(5 if k % 2 == 0 else 15)
        sent.append(m)
        fired += d.on_message("/battery", m, now)
    rising = [f for f in fired if f.event.name == "edge"]
    falling = [f for f in fired if f.event.name == "falling"]
    assert [f.data["/battery"] for f in rising] == sent[0::2]
    assert [f.data["/battery"] for f in falling] == sent[1::2]
    assert len(d._heap) <= 2 * 2 + 64  # superseded wakes are compacted away


# --- construction and bookkeeping -----------------------------------------------------------

def test_events_topics_and_refusals() -> None:
    """events/topics are read-only views; an event twice or one topic as two types is refused."""
    low = Event(BATTERY.msg.data < 10, name="low")
    hot = Event(TEMP.msg.data > 50, name="hot")
    d = EventDispatcher([low, hot])
    assert d.events == (low, hot) and set(d.topics) == {"/battery", "/temp"}
    with pytest.raises(InvalidCondition, match="already indexed"):
        EventDispatcher([low, low])
    with pytest.raises(InvalidCondition, match="Int32"):
        EventDispatcher([low, Event(Topic(name="/battery", msg_type=Int32).msg.data < 1, name="int")])


def test_reset_clears_wakes_and_rearms_edges() -> None:
    """reset(): no wake pending, edges and holds start over; the cache stays."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, on_change=True, name="edge"),
                         Event(TEMP.msg.data > 50, hold_for=1.0, name="hot")])
    feed(d, [(0.0, "/battery", 5), (0.0, "/temp", 60)])
    assert d.wake_at() == 1.0
    d.reset()
    assert d.wake_at() is None and d.on_tick(5.0) == []
    assert "/battery" in d.cache
    assert times(feed(d, [(0.5, "/battery", 5)])) == [0.5]


def test_tick_with_nothing_due() -> None:
    """on_tick before any wake is due, or with none, returns nothing and changes nothing."""
    d = EventDispatcher([Event(BATTERY.msg.data < 10, hold_for=1.0)])
    assert d.on_tick(0.0) == [] and d.wake_at() is None
    feed(d, [(0.0, "/battery", 5)])
    assert d.on_tick(0.5) == [] and d.wake_at() == 1.0
    assert math.isclose(d.wake_at() or 0.0, 1.0)


# --- topics actions read, and the whole cache in a firing ------------------------------------------
def test_a_firing_carries_the_whole_cache_and_the_topics_actions_read() -> None:
    """`also_read` topics are subscribed to (in `topics`), cached, evaluated by no event; a firing's data is every
    topic held (another event's too); a topic the condition does not read is left out once older than its
    data_timeout, while the condition's own topic is in whatever its age."""
    odom = Topic(name="/odom", msg_type=Float32, data_timeout=0.5)
    d = EventDispatcher([Event(BATTERY.msg.data < 10.0, name="low"), Event(TEMP.msg.data > 90.0, name="hot")],
                        also_read=[odom])
    assert set(d.topics) == {"/battery", "/temp", "/odom"}
    assert d.on_message("/odom", msg(3.0), 0.0) == [] and d.cache["/odom"].data == 3.0
    assert d.on_message("/temp", msg(20.0), 0.1) == []
    (fired,) = d.on_message("/battery", msg(5.0), 0.2)
    assert {k: v.data for k, v in fired.data.items()} == {"/odom": 3.0, "/temp": 20.0, "/battery": 5.0}
    assert dict(fired.values) == {"/battery.data": 5.0}
    (late,) = d.on_message("/temp", msg(95.0), 0.9)  # /odom is 0.9 s old: stale, left out
    assert set(late.data) == {"/battery", "/temp"}
    assert d.evaluations == 3  # one per /temp or /battery message: the /odom message evaluated nothing


def test_a_topic_read_as_two_types_by_an_event_and_an_action_is_refused() -> None:
    from ros_sugar.errors import InvalidConfig

    with pytest.raises(InvalidConfig, match="topic '/battery' is read as std_msgs/msg/Float32 and as "
                                            "std_msgs/msg/Int32 by an action's argument"):
        EventDispatcher([Event(BATTERY.msg.data < 10.0, name="low")],
                        also_read=[Topic(name="/battery", msg_type=Int32)])


def test_a_message_fires_a_multi_topic_event_once() -> None:
    """(a > 0) & (b > 0): one /b message and three /a messages fire once (the first /a); a new /b fires again
    with the latest /a; that firing consumed both, so a wake cannot fire it again on them either."""
    d = EventDispatcher([Event((BATTERY.msg.data > 0) & (TEMP.msg.data > 0), name="both")])
    fired = feed(d, [(0.0, "/temp", 1), (0.1, "/battery", 1), (0.2, "/battery", 2), (0.3, "/battery", 3)])
    assert times(fired) == [0.1] and fired[0].data["/battery"].data == 1
    again = feed(d, [(0.4, "/temp", 2)])
    assert times(again) == [0.4] and again[0].data["/battery"].data == 3
    assert feed(d, [(0.45, "/battery", -1), (0.5, "/battery", 4)]) == []  # /temp's message is consumed
    assert times(feed(d, [(0.6, "/temp", 3)])) == [0.6]
    d.reset()  # a new bringup forgets what was consumed
    assert times(feed(d, [(0.7, "/battery", 5)])) == [0.7]


def test_consuming_leaves_single_topic_and_edge_events_alone() -> None:
    """A single-topic event fires on every TRUE message; an on_change AND keeps its edge (no consumption: the
    UNKNOWN it would read would make each new pair a new edge)."""
    single = EventDispatcher([Event(BATTERY.msg.data > 0, name="one")])
    assert times(feed(single, [(0.0, "/battery", 1.0), (0.1, "/battery", 2.0)])) == [0.0, 0.1]
    edge = EventDispatcher([Event((BATTERY.msg.data > 0) & (TEMP.msg.data > 0), on_change=True, name="edge")])
    steps = [(0.0, "/temp", 1.0), (0.1, "/battery", 1.0), (0.2, "/temp", 2.0), (0.3, "/battery", 2.0)]
    assert times(feed(edge, steps)) == [0.1]


def test_keep_event_delay_does_not_refire_on_consumed_messages() -> None:
    """A multi-topic event with keep_event_delay: the wake at the end of the delay finds its data consumed and
    stays silent; one new message is not enough, a new message on both is."""
    d = EventDispatcher([Event((BATTERY.msg.data > 0) & (TEMP.msg.data > 0), keep_event_delay=0.5, name="k")])
    assert times(feed(d, [(0.0, "/temp", 1), (0.1, "/battery", 1)])) == [0.1]
    assert tick_all(d, 1.0) == []
    assert feed(d, [(1.0, "/battery", 2)]) == []  # /temp's message is still the one consumed
    assert times(feed(d, [(1.1, "/temp", 2)])) == [1.1]
