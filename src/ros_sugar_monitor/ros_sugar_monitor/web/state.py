"""`WebState`: what ``sugar web`` shows, aggregated from plain dicts. Pure: no ROS, time passed in.

The ROS side (`ros_sugar_monitor.web.ros_side`) turns each message into a dict and calls one method:

- `set_components`: the rows of ``sugar status`` (`cli.live.StatusView.components`); a change of a
  component's lifecycle state or level becomes a timeline item (``component``).
- `on_trace`: one ``EventTrace`` (an action of a firing): a ``firing`` (or ``failure``) item, and the
  event's last firing and count of traces.
- `on_recovery`: one ``RecoveryEpisode`` record: a ``recovery`` item (``respawn`` for the Launcher's,
  whose attempts are respawns), and the component's current episode.
- `on_event_states`: the Monitor's snapshot (`ros_sugar_monitor.event_states`): each event's state, and
  a point per numeric leaf value into a bounded series (the timeline's value lines).

`view` is the whole page state as JSON-friendly data; `timeline_since(seq)` the items after `seq`.
Everything is bounded: the timeline keeps `MAX_TIMELINE` items, each series `MAX_POINTS` points, at most
`MAX_SERIES` series. Thread-safe (one lock); `listener` is called (outside the lock) after each change.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["MAX_POINTS", "MAX_SERIES", "MAX_TIMELINE", "WebState"]

MAX_TIMELINE = 2000  # items kept (the page gets the last ones on connect)
MAX_POINTS = 600  # points per value series
MAX_SERIES = 32  # value series kept
INITIAL_ITEMS = 500  # timeline items a new page gets


def _numeric(value: Any) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        return float(value)
    return None


class WebState:
    def __init__(self, *, mode: str = "live", allow_actions: bool = False, source: str = "") -> None:
        self.mode = mode  # "live" or "replay"
        self.allow_actions = allow_actions
        self.source = source  # what is watched: the namespace, or the recording
        self.listener: Callable[[], None] | None = None
        self._lock = threading.Lock()
        self.version = 0  # bumped on every change of what `view` returns
        self._seq = 0
        self._timeline: deque[dict[str, Any]] = deque(maxlen=MAX_TIMELINE)
        self._components: dict[str, dict[str, Any]] = {}
        self._episodes: dict[str, dict[str, Any]] = {}  # component -> its latest recovery record
        self._events: dict[str, dict[str, Any]] = {}  # event name -> the Monitor's state of it
        self._traces: dict[str, dict[str, Any]] = {}  # event name -> {"count", "last"}
        self._series: dict[str, deque[tuple[float, float]]] = {}
        self.monitor = ""
        self.replay: dict[str, Any] | None = None  # replay mode: the recording's summary

    # --- feeding --------------------------------------------------------------------------------
    def _item(self, t: float, kind: str, text: str, **extra: Any) -> None:
        self._seq += 1
        self._timeline.append({"seq": self._seq, "t": t, "kind": kind, "text": text, **extra})

    def _changed(self) -> None:
        self.version += 1

    def _notify(self) -> None:
        listener = self.listener
        if listener is not None:
            listener()

    def set_components(self, rows: Iterable[Mapping[str, Any]], now: float) -> None:
        """The components as `StatusView.components` gives them, at wall time `now`."""
        changed = False
        with self._lock:
            seen = set()
            for row in rows:
                name = str(row["name"])
                seen.add(name)
                old = self._components.get(name)
                new = dict(row)
                if old is None or (old["lifecycle"], old["level"]) != (new["lifecycle"], new["level"]):
                    was = "" if old is None else f"{old['lifecycle']} {old['level']} -> "
                    self._item(now, "component", f"{name}: {was}{new['lifecycle']} {new['level']}", component=name,
                               lifecycle=new["lifecycle"], level=new["level"])
                    changed = True
                if old != new:
                    changed = True
                self._components[name] = new
            for name in set(self._components) - seen:
                del self._components[name]
                changed = True
            if changed:
                self._changed()
        if changed:
            self._notify()

    def on_trace(self, trace: Mapping[str, Any]) -> None:
        """One EventTrace: ``event``, ``action``, ``success``, ``outcome``, ``values`` (dict), ``latency_s``,
        ``t`` (wall seconds), ``text`` (its `trace_line`)."""
        with self._lock:
            name = str(trace["event"])
            kind = "firing" if trace["success"] else "failure"
            self._item(float(trace["t"]), kind, str(trace["text"]), event=name, action=trace["action"],
                       values=dict(trace.get("values") or {}))
            tally = self._traces.setdefault(name, {"count": 0, "last": None})
            tally["count"] += 1
            tally["last"] = {"t": trace["t"], "action": trace["action"], "success": trace["success"],
                             "outcome": trace["outcome"], "values": dict(trace.get("values") or {})}
            self._changed()
        self._notify()

    def on_recovery(self, record: Mapping[str, Any]) -> None:
        """One RecoveryEpisode: ``component``, ``source``, ``episode``, ``state``, ``closed``, ``attempts``
        (list of {"action", "outcome"}), ``trigger``, ``detail``, ``t``, ``text``."""
        with self._lock:
            component = str(record["component"])
            respawn = record["source"] == "launcher" or any("respawn" in str(a.get("action", ""))
                                                           for a in record.get("attempts", []))
            self._item(float(record["t"]), "respawn" if respawn else "recovery", str(record["text"]),
                       component=component, state=record["state"], closed=bool(record["closed"]))
            self._episodes[component] = dict(record)
            self._changed()
        self._notify()

    def on_event_states(self, snapshot: Mapping[str, Any], now: float) -> None:
        """The Monitor's event-state snapshot, received at wall time `now`."""
        with self._lock:
            self.monitor = str(snapshot.get("monitor", ""))
            events = snapshot.get("events") or []
            self._events = {str(e["name"]): dict(e) for e in events if isinstance(e, Mapping) and "name" in e}
            for e in self._events.values():
                for leaf in _leaves(e.get("tree")):
                    value = _numeric(leaf.get("value"))
                    label = str(leaf.get("field") or leaf.get("leaf", ""))  # one series per field read
                    if value is None or not label:
                        continue
                    series = self._series.get(label)
                    if series is None:
                        if len(self._series) >= MAX_SERIES:
                            continue
                        series = self._series[label] = deque(maxlen=MAX_POINTS)
                    if not series or series[-1][1] != value:
                        series.append((now, value))
            self._changed()
        self._notify()

    def load_replay(self, summary: Mapping[str, Any], entries: Iterable[Mapping[str, Any]],
                    series: Mapping[str, Iterable[tuple[float, float]]], events: Iterable[Mapping[str, Any]]) -> None:
        """Replay mode: the recording's `summary`, its firings (`TimelineEntry.to_dict` with ``t`` made wall
        time and ``text``), its value series and its events (name, condition, options)."""
        with self._lock:
            self.replay = dict(summary)
            for entry in entries:
                self._item(float(entry["t"]), "firing", str(entry["text"]), event=entry["event"],
                           values=dict(entry.get("values") or {}), action=", ".join(entry.get("actions") or []))
                tally = self._traces.setdefault(str(entry["event"]), {"count": 0, "last": None})
                tally["count"] += 1
                tally["last"] = {"t": entry["t"], "action": ", ".join(entry.get("actions") or []), "success": True,
                                 "outcome": "replayed", "values": dict(entry.get("values") or {})}
            for label, points in list(series.items())[:MAX_SERIES]:
                self._series[label] = deque(list(points)[-MAX_POINTS:], maxlen=MAX_POINTS)
            self._events = {str(e["name"]): dict(e) for e in events}
            self._changed()
        self._notify()

    # --- reading --------------------------------------------------------------------------------
    def view(self) -> dict[str, Any]:
        """The page state (without the timeline): components with their episode, events, series."""
        with self._lock:
            components = []
            for name, row in sorted(self._components.items()):
                episode = self._episodes.get(name)
                components.append({**row, "episode": None if episode is None else {
                    k: episode.get(k) for k in ("source", "episode", "state", "closed", "trigger", "detail",
                                                "attempts")}})
            for name in sorted(set(self._episodes) - set(self._components)):  # heard of only in a record
                episode = self._episodes[name]
                components.append({"name": name, "lifecycle": "?", "level": "-", "verdict": "-",
                                   "heartbeat_age": None, "restarts": "-", "recovery": "-", "message": "",
                                   "stale": True, "episode": {k: episode.get(k) for k in (
                                       "source", "episode", "state", "closed", "trigger", "detail", "attempts")}})
            names = list(self._events) + sorted(set(self._traces) - set(self._events))
            events = []
            for name in names:
                tally = self._traces.get(name, {"count": 0, "last": None})
                events.append({**self._events.get(name, {"name": name, "condition": "", "tree": None, "holds": [],
                                                         "truth": None, "fired": None, "polled": False}),
                               "traces": tally["count"], "last_trace": tally["last"]})
            return {"version": self.version, "mode": self.mode, "source": self.source, "monitor": self.monitor,
                    "allow_actions": self.allow_actions, "replay": self.replay, "components": components,
                    "events": events, "series": {k: list(v) for k, v in self._series.items()},
                    "last_seq": self._seq}

    def timeline_since(self, seq: int, limit: int = INITIAL_ITEMS) -> list[dict[str, Any]]:
        """The timeline items after `seq`, at most the last `limit` of them."""
        with self._lock:
            items = [i for i in self._timeline if i["seq"] > seq]
        return items[-limit:]

    def component_names(self) -> set[str]:
        with self._lock:
            return set(self._components)


def _leaves(node: Any) -> Iterable[Mapping[str, Any]]:
    if not isinstance(node, Mapping):
        return
    if "leaf" in node:
        yield node
        return
    for child in node.get("children") or []:
        yield from _leaves(child)
