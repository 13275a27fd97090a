"""(b) Per-message cost with 1 / 100 / 1,000 / 10,000 events, of which 1 reads the topic; the
baseline is the 1-event case, measured the same way in the same run.

- index + evaluate + trigger: the topic index lookup and the one event's evaluation and trigger;
- `EventDispatcher.on_message`: the Monitor's engine (catch-up check, index, cache, evaluate,
  trigger, the firing's snapshot); the event fires on every message;
- the Monitor node's own subscription callback (the function rclpy calls with each message:
  dispatcher + wake timer), on a real node that is not spun; the event does not fire (a firing's
  log line and action are per firing, not per message). The other events read 10 other topics.
"""

from __future__ import annotations

import timeit
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from typing import Any

from _common import Figure, figure
from conditions import messages, per_call

SECTION = "b dispatch"
SIZES = (1, 100, 1_000, 10_000)
N = 200_000
ROUNDS = 15


def interleaved(calls: dict[int, Callable[[], Any]], number: int) -> dict[int, float]:
    """Best-of-ROUNDS seconds per call of each, the sizes taken in turn in every round (so that the
    load of a shared machine falls on all of them alike)."""
    best = {k: float("inf") for k in calls}
    for _ in range(ROUNDS):
        for k, fn in calls.items():
            best[k] = min(best[k], timeit.timeit(fn, number=number) / number)
    return best


def _others(count: int, topics: int | None = None) -> list[Any]:
    from ros_sugar.core import Event
    from ros_sugar.io import Topic
    from ros_sugar.io.supported_types import Float32

    names = [f"/other_{i if topics is None else i % topics}" for i in range(count)]
    made: dict[str, Any] = {}
    return [Event(made.setdefault(name, Topic(name=name, msg_type=Float32)).msg.data > float(i), name=f"other_{i}")
            for i, name in enumerate(names)]


def run() -> list[Figure]:
    import rclpy
    from rclpy.context import Context
    from rclpy.utilities import try_shutdown

    from ros_sugar.core import Event, EventIndex, TopicCache
    from ros_sugar.core.dispatch import EventDispatcher
    from ros_sugar.io import Topic
    from ros_sugar.io.supported_types import Float32
    from ros_sugar_monitor import Monitor

    battery = Topic(name="/battery_level", msg_type=Float32)
    msg = messages()["/battery_level"]
    figures: list[Figure] = []

    @contextmanager
    def index_call(total: int) -> Iterator[Callable[[], Any]]:
        timed = TopicCache(clock=lambda: 0.0)
        events = [Event(battery.msg.data < 10.0, name="reads_battery"), *_others(total - 1)]
        index = EventIndex(events)
        triggers = {e.id: e.trigger() for e in events}

        def on_message() -> int:
            timed.put("/battery_level", msg, received_at=0.0)
            fired = 0
            for event in index.events_for("/battery_level"):
                fired += triggers[event.id].update(0.0, event.condition.truth(timed, 0.0))
            return fired

        yield on_message

    @contextmanager
    def on_message_call(total: int) -> Iterator[Callable[[], Any]]:
        events = [Event(battery.msg.data < 10.0, name="reads_battery"), *_others(total - 1)]
        dispatcher = EventDispatcher(events, clock=lambda: 0.0)
        assert len(dispatcher.on_message("/battery_level", msg, 0.0)) == 1
        yield lambda: dispatcher.on_message("/battery_level", msg, 0.0)

    context = Context()
    rclpy.init(context=context)

    @contextmanager
    def monitor_call(total: int) -> Iterator[Callable[[], Any]]:
        events = [Event(battery.msg.data > 50.0, name="reads_battery"), *_others(total - 1, topics=10)]
        monitor = Monitor(f"bench_dispatch_{total}", events_actions={e: [] for e in events})
        monitor.init_node(context=context)
        try:
            callback = next(s.callback for s in monitor.subscriptions if s.topic_name == "/battery_level")
            yield lambda: callback(msg)
        finally:
            monitor.destroy_node()

    try:
        for label, make, number in (("index + evaluate + trigger", index_call, N // 8),
                                    ("EventDispatcher.on_message", on_message_call, N // 8),
                                    ("Monitor subscription callback", monitor_call, N // 16)):
            with ExitStack() as stack:
                calls = {total: stack.enter_context(make(total)) for total in SIZES}
                cost = interleaved(calls, number)
            for total in SIZES:
                figures.append(figure(SECTION, f"{label}, {total:,} events (1 reads the topic) vs 1 event",
                                      cost[total] * 1e9, cost[1] * 1e9, "ns", ratio_at_most=1.2))
        unread = EventDispatcher([Event(battery.msg.data < 10.0)], clock=lambda: 0.0)
        skip = per_call(lambda: unread.on_message("/nobody_reads_this", msg, 0.0), N)
        base = per_call(lambda: unread.on_message("/battery_level", msg, 0.0), N)
        figures.append(figure(SECTION, "EventDispatcher.on_message, a topic no event reads vs one it reads",
                              skip * 1e9, base * 1e9, "ns", target=""))
    finally:
        try_shutdown(context=context)
    return figures
