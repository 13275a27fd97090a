"""`Partitions`: the Monitor's episodes of components of another host that it cannot hear.

A component of another host (`MonitorOptions.hosts`) whose heartbeat is lost past its
``heartbeat_timeout`` is ``UNREACHABLE`` (`HealthWatch`), not dead: over a network partition its
process may run on, so nothing restarts it from here (its own host's agent respawns a crash).
While it is unreachable:

- an action aimed at it (a method of it, a built-in naming it) fails at once with outcome
  ``unreachable: ...`` (`refuse`): nothing is sent, nothing queues; each refusal is counted, per
  event and action;
- the episode is one ``RecoveryEpisode`` record (source ``partition``): opened when it is marked,
  closed (``recovered``) when it is heard again, its detail saying how long it lasted and what was
  refused.

Pure: verdicts and times passed in; the Monitor publishes the records and the trace lines.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping

import attrs

from ros_sugar.core.recovery_record import EpisodeRecord

from .health import Health, Verdict

__all__ = ["PARTITION_EVENT", "UNREACHABLE", "Change", "Partitions"]

UNREACHABLE = "unreachable"  # the outcome of an action refused because its component is unreachable
PARTITION_EVENT = "sugar/partition"  # the event name of the trace lines (/sugar/events) of a change
SOURCE = "partition"


@attrs.frozen
class Change:
    """A component became unreachable (`reachable` False) or reachable again; its episode's record."""

    component: str
    host: str
    reachable: bool
    line: str
    record: EpisodeRecord


@attrs.define
class _Open:
    record: EpisodeRecord
    refused: Counter[str] = attrs.Factory(Counter)


class Partitions:
    """``Partitions({component: host})``; see the module docstring."""

    def __init__(self, hosts: Mapping[str, str]) -> None:
        self.hosts = dict(hosts)
        self._open: dict[str, _Open] = {}
        self._episodes: Counter[str] = Counter()
        self.refused_total = 0
        self.refused: Counter[str] = Counter()  # per component, over the whole life

    def unreachable(self, component: str | None) -> bool:
        return component is not None and component in self._open

    def observe(self, verdicts: Iterable[Verdict], now: float, wall: float) -> list[Change]:
        """The changes of the components of another host in `verdicts`."""
        changes = []
        for v in verdicts:
            host = self.hosts.get(v.component)
            if host is None:
                continue
            episode = self._open.get(v.component)
            if v.health is Health.UNREACHABLE and episode is None:
                self._episodes[v.component] += 1
                record = EpisodeRecord(v.component, SOURCE, self._episodes[v.component], 0,
                                       f"unreachable (host '{host}'): {v.detail}", now, wall)
                record.detail = "no heartbeat: dead or cut off by the network; not restarted from here"
                self._open[v.component] = _Open(record)
                changes.append(Change(v.component, host, False, f"component '{v.component}' (host '{host}') "
                                      f"unreachable: {v.detail}", record))
            elif episode is not None and v.health not in (Health.UNREACHABLE, Health.STOPPED):
                del self._open[v.component]
                refused = sum(episode.refused.values())
                what = "; ".join(f"{k} x{n}" for k, n in episode.refused.most_common(5))
                lasted = now - episode.record.started
                detail = (f"reachable again after {lasted:.1f} s; {refused} action(s) refused"
                          + (f": {what}" if what else ""))
                episode.record.move("recovered", detail)
                changes.append(Change(v.component, host, True, f"component '{v.component}' (host '{host}') "
                                      f"{detail}", episode.record))
        return changes

    def refuse(self, component: str | None, what: str) -> str | None:
        """The outcome of an action aimed at `component` (`what`: ``event 'e' -> label``) if it is
        unreachable now (counted), else None (the action runs)."""
        episode = self._open.get(component) if component is not None else None
        if episode is None or component is None:
            return None
        episode.refused[what] += 1
        self.refused[component] += 1
        self.refused_total += 1
        return (f"{UNREACHABLE}: component '{component}' (host '{self.hosts[component]}') is not heard "
                f"(refused at once, {self.refused[component]} so far)")
