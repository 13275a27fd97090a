"""HealthEpisodes and RecoveryTally on a fake clock: the Monitor's episode records, and the count of
everyone's records for /diagnostics."""

from __future__ import annotations

from typing import Any

import attrs

from ros_sugar.core import Backoff, StatusLevel
from ros_sugar.core.recovery_record import EpisodeRecord
from ros_sugar_monitor.health import HealthWatch, RestartPolicy
from ros_sugar_monitor.health_episodes import HealthEpisodes
from ros_sugar_monitor.recovery_tally import RecoveryTally, episode_text

POLICY = RestartPolicy(start_grace=2.0, failure_timeout=3.0, lifecycle_deadline=1.0, respawn_deadline=2.0,
                       max_retries=3, backoff=Backoff(initial=0.5, factor=2.0, max_delay=4.0), stable_after=5.0)
H = StatusLevel.HEALTHY


class Fed:
    """A watch and its episode log, fed the way the Monitor feeds them; `records` is what it would publish."""

    def __init__(self, policy: RestartPolicy = POLICY) -> None:
        self.watch = HealthWatch({"nav": 1.0}, started_at=0.0, policy=policy)
        self.log = HealthEpisodes()
        self.records: list[dict[str, Any]] = []

    def look(self, now: float, *, restart_ok: bool | None = None) -> None:
        for restart in self.watch.due_restarts(now):
            self._keep(self.log.restarted(restart, level=2, instance="nav-1", now=now, wall=1000.0 + now))
            if restart_ok is not None:
                self.watch.restart_done(restart, restart_ok, now)
                record = self.log.done(restart, restart_ok, now)
                if record is not None:
                    self._keep(record)
        for verdict in self.watch.verdicts(now):
            record = self.log.observe(verdict, now)
            if record is not None:
                self._keep(record)

    def beat(self, start: float, stop: float, level: StatusLevel = H) -> None:
        t = start
        while t <= stop + 1e-9:
            self.watch.heard("nav", level, "broken", t)
            self.look(t)
            t += 0.25

    def _keep(self, record: EpisodeRecord) -> None:
        self.records.append(record.to_dict())


def test_an_episode_that_gives_up_is_one_record_with_every_restart() -> None:
    """Silent for good: one episode, lifecycle restart then respawns (an escalation), each later one making
    the one before unverified; closed 'gave_up' with the watch's reason once max_retries is spent."""
    fed = Fed()
    fed.beat(0.0, 1.0)
    for t in (2.0, 3.0, 5.0, 7.0):
        fed.look(t)
    last = fed.records[-1]
    assert (last["state"], last["closed"], last["episode"], last["instance_id"]) == ("gave_up", True, 1, "nav-1")
    assert [a["action"] for a in last["attempts"]] == ["lifecycle restart", "respawn", "respawn"]
    assert [a["outcome"] for a in last["attempts"]] == ["unverified"] * 3
    assert last["escalations"] == ["lifecycle restart -> respawn", "give-up"]
    assert "no heartbeat for 1.0 s" in str(last["trigger"]) and "gave up after 3 restart(s)" in str(last["detail"])
    assert [r["closed"] for r in fed.records].count(True) == 1
    fed.look(8.0)
    assert fed.records[-1] is last                      # nothing more after the close


def test_an_episode_that_recovers_closes_recovered_and_the_next_is_number_two() -> None:
    """A restart reported done (verifying), ALIVE for stable_after: closed 'recovered', the attempt verified;
    the next trouble opens episode 2."""
    fed = Fed()
    fed.beat(0.0, 1.0)
    fed.look(2.0, restart_ok=True)
    assert (fed.records[-1]["state"], fed.records[-1]["attempts"][0]["outcome"]) == (
        "verifying", "verifying")
    fed.beat(2.25, 7.5)
    closed = fed.records[-1]
    assert (closed["state"], closed["closed"]) == ("recovered", True)
    assert closed["attempts"][0]["outcome"] == "verified"
    fed.look(9.0)
    assert (fed.records[-1]["episode"], fed.records[-1]["closed"]) == (2, False)


def test_a_failed_restart_is_an_attempt_failed_and_an_older_outcome_is_ignored() -> None:
    """restart_done(False): the attempt 'failed' with its detail; the outcome of an older restart changes nothing."""
    fed = Fed(attrs.evolve(POLICY, lifecycle_deadline=10.0))
    fed.beat(0.0, 1.0)
    (first,) = fed.watch.due_restarts(2.0)
    fed.log.restarted(first, level=2, instance="", now=2.0, wall=0.0)
    fed.watch.restart_done(first, False, 2.1)
    record = fed.log.done(first, False, 2.1, "raised TimeoutError")
    assert record is not None and record.attempts[0].outcome == "failed"
    assert record.attempts[0].detail == "raised TimeoutError"
    (second,) = fed.watch.due_restarts(2.5)
    fed.log.restarted(second, level=2, instance="", now=2.5, wall=0.0)
    assert fed.log.done(first, True, 2.6) is None
    assert [a.outcome for a in record.attempts] == ["failed", "running"]


def _msg(component: str, source: str, episode: int, state: str, closed: bool, attempts: int = 1,
         detail: str = "") -> object:
    @attrs.define
    class Msg:  # the fields of a RecoveryEpisode the tally reads
        component: str
        source: str
        episode: int
        state: str
        closed: bool
        attempts: list[object]
        detail: str

    return Msg(component, source, episode, state, closed, [object()] * attempts, detail)


def test_the_tally_counts_episodes_and_a_give_up_holds_until_a_newer_one_or_healthy() -> None:
    """Episodes counted once per source and number; the latest closed gave_up is 'given up' until a newer
    episode starts, or the component is heard healthy after it (not before)."""
    tally = RecoveryTally()
    tally.heard(_msg("nav", "fallbacks", 1, "recovering", False, 2), 1.0)
    assert (tally.of("nav").recoveries, tally.of("nav").last) == (1, "recovering 2 attempts")
    tally.heard(_msg("nav", "fallbacks", 1, "gave_up", True, 3, "restart x3 spent"), 2.0)
    t = tally.of("nav")
    assert (t.recoveries, t.gave_up, t.given_up, t.last) == (1, 1, True, "given up")
    assert t.given_up_detail == "given up by the fallbacks: restart x3 spent"
    tally.healthy("nav", 1.5)                           # a heartbeat from before the give-up
    assert tally.of("nav").given_up
    tally.healthy("nav", 2.5)
    assert not tally.of("nav").given_up
    tally.heard(_msg("nav", "launcher", 1, "gave_up", True), 3.0)
    assert tally.of("nav").given_up and tally.of("nav").recoveries == 2
    tally.heard(_msg("nav", "monitor", 1, "recovering", False), 4.0)
    assert not tally.of("nav").given_up and tally.of("nav").recoveries == 3 and tally.of("nav").gave_up == 2
    assert tally.of("other").recoveries == 0 and not tally.of("other").given_up


def test_episode_text() -> None:
    """One phrase per state: open ones with their attempts, a give-up as 'given up'."""
    assert episode_text("recovering", 1, False) == "recovering 1 attempt"
    assert episode_text("verifying", 2, False) == "verifying 2 attempts"
    assert episode_text("gave_up", 3, True) == "given up"
    assert episode_text("recovered", 1, True) == "recovered"
