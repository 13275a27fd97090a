"""`HealthEpisodes`: the Monitor's health-policy episodes as ``EpisodeRecord`` (source ``"monitor"``).

Pure: no rclpy, time passed in. The Monitor feeds it what its `HealthWatch` does and publishes
every record it returns on ``sugar/recoveries`` (``record.to_msg()``). Rules, per component:

1. An episode's record opens with its first restart (`restarted`): trigger = the restart's reason,
   level = the failure level last reported, instance = the instance expected then.
2. Each restart is an attempt (``"lifecycle restart"`` or ``"respawn"``); a change of kind is an
   escalation line. Its outcome: ``failed`` when reported failed (`done`), ``verifying`` when
   reported done; a later restart in the same episode makes an attempt still out (``running``,
   ``verifying``) ``unverified``; a ``failed`` one stays failed.
3. The episode ends (`observe`, with the watch's verdict): ``gave_up`` when the watch gave up
   (its detail is the record's), ``recovered`` when its restart count went back to 0 (ALIVE for
   ``stable_after``; the last attempt ``verified``), ``cancelled`` when the component was
   stopped on purpose. The closing record has ``closed`` true; the next trouble opens episode n+1.
"""

from __future__ import annotations

import attrs

from ros_sugar.core.recovery_record import EpisodeRecord

from .health import Health, Restart, RestartKind, Verdict

__all__ = ["HealthEpisodes"]

_ACTIONS = {RestartKind.LIFECYCLE: "lifecycle restart", RestartKind.RESPAWN: "respawn"}


@attrs.define
class _Open:
    record: EpisodeRecord
    kind: RestartKind
    attempt: int  # the restart number of the last attempt (Restart.attempt)


class HealthEpisodes:
    """``HealthEpisodes()``: `restarted`, `done`, `observe`; each returns the record to publish, or None."""

    def __init__(self) -> None:
        self._open: dict[str, _Open] = {}
        self._count: dict[str, int] = {}

    def open_record(self, component: str) -> EpisodeRecord | None:
        episode = self._open.get(component)
        return None if episode is None else episode.record

    def restarted(self, restart: Restart, *, level: int, instance: str, now: float, wall: float) -> EpisodeRecord:
        """The watch gave `restart` at `now` (`wall`: time.time()); rules 1 and 2."""
        name = restart.component
        episode = self._open.get(name)
        if episode is None:
            number = self._count[name] = self._count.get(name, 0) + 1
            record = EpisodeRecord(component=name, source="monitor", episode=number, level=level,
                                   trigger=restart.reason, started=now, started_wall=wall, instance_id=instance)
            episode = self._open[name] = _Open(record, restart.kind, restart.attempt)
        else:
            record = episode.record
            record.end("unverified", now, f"still in trouble: {restart.reason}")
            if restart.kind is not episode.kind:
                record.escalate(f"{_ACTIONS[episode.kind]} -> {_ACTIONS[restart.kind]}")
            episode.kind, episode.attempt = restart.kind, restart.attempt
        record.begin(_ACTIONS[restart.kind], now)
        record.move("recovering", restart.reason)
        return record

    def done(self, restart: Restart, success: bool, now: float, detail: str = "") -> EpisodeRecord | None:
        """The outcome of `restart` (rule 2); an outcome of an older restart than the last is ignored."""
        episode = self._open.get(restart.component)
        if episode is None or episode.attempt != restart.attempt:
            return None
        record = episode.record
        record.end("verifying" if success else "failed", now, detail)
        if success:
            record.move("verifying", "waiting for the component to be ALIVE")
        return record

    def observe(self, verdict: Verdict, now: float) -> EpisodeRecord | None:
        """The watch's verdict of a component now: the closing record when its episode ended (rule 3)."""
        episode = self._open.get(verdict.component)
        if episode is None:
            return None
        record = episode.record
        if verdict.gave_up:
            record.end("unverified", now, "still in trouble")
            record.escalate("give-up")
            record.move("gave_up", f"max_retries spent: {verdict.detail}")
        elif verdict.health is Health.STOPPED:
            record.end("cancelled", now)
            record.move("cancelled", "stopped on purpose")
        elif verdict.attempts == 0:
            record.end("verified", now)
            record.move("recovered", "ALIVE for stable_after")
        else:
            return None
        del self._open[verdict.component]
        return record
