"""`TopicCache`: the latest message of each topic and when it arrived (Sugarcoat's blackboard)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any


class TopicCache(Mapping[str, Any]):
    """A mapping topic name -> latest message, which also records each message's arrival time.

    `clock` gives seconds on a monotonic scale (a fake clock in tests). Conditions evaluated
    on a TopicCache treat a message older than its topic's ``data_timeout`` as unknown.
    """

    __slots__ = ("clock", "messages", "received")

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self.messages: dict[str, Any] = {}
        self.received: dict[str, float] = {}

    def put(self, topic_name: str, msg: Any, received_at: float | None = None) -> None:
        self.received[topic_name] = self.clock() if received_at is None else received_at
        self.messages[topic_name] = msg

    def __getitem__(self, topic_name: str) -> Any:
        return self.messages[topic_name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.messages)

    def __len__(self) -> int:
        return len(self.messages)
