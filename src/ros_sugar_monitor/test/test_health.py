"""HealthWatch on a fake clock: verdicts from heartbeats, and the restart policy's episodes."""

from __future__ import annotations

import math

import attrs
import pytest

from ros_sugar.core import Backoff, StatusLevel
from ros_sugar.errors import InvalidConfig, SugarError
from ros_sugar_monitor.health import (
    Health,
    HealthWatch,
    Restart,
    RestartKind,
    RestartPolicy,
    UnknownComponent,
)

POLICY = RestartPolicy(start_grace=2.0, failure_timeout=3.0, lifecycle_deadline=1.0, respawn_deadline=2.0,
                       max_retries=3, backoff=Backoff(initial=0.5, factor=2.0, max_delay=4.0), stable_after=5.0)
H, FAIL = StatusLevel.HEALTHY, StatusLevel.FAILURE_COMPONENT_LEVEL
LIFECYCLE, RESPAWN = RestartKind.LIFECYCLE, RestartKind.RESPAWN


def watch(policy: RestartPolicy = POLICY) -> HealthWatch:
    return HealthWatch({"nav": 1.0}, started_at=0.0, policy=policy)


def two() -> HealthWatch:
    return HealthWatch({"nav": 1.0, "bat": 0.5}, started_at=0.0, policy=POLICY)


def beat(w: HealthWatch, name: str, start: float, stop: float, level: StatusLevel = H, period: float = 0.25) -> None:
    """Heartbeats of `name` at `period` from `start` up to and including `stop`."""
    for k in range(round((stop - start) / period) + 1):
        w.heard(name, level, "" if level is H else "broken", start + k * period)


def health(w: HealthWatch, name: str, now: float) -> Health:
    return w.verdict(name, now).health


def kinds(restarts: list[Restart]) -> list[tuple[str, RestartKind, int]]:
    return [(r.component, r.kind, r.attempt) for r in restarts]


# --- verdicts -------------------------------------------------------------------------------

def test_verdicts_alive_failed_silent_with_age() -> None:
    """HEALTHY in time is ALIVE, a failure level FAILED, a heartbeat heartbeat_timeout old SILENT."""
    w = watch()
    w.heard("nav", H, "", 1.0)
    v = w.verdict("nav", 1.5)
    assert (v.health, v.age, v.level, v.gave_up, v.detail) == (Health.ALIVE, 0.5, H, False, "healthy")
    w.heard("nav", FAIL, "lidar lost", 1.6)
    v = w.verdict("nav", 2.0)
    assert v.health is Health.FAILED and v.msg == "lidar lost" and "FAILURE_COMPONENT_LEVEL" in v.detail
    assert health(w, "nav", math.nextafter(2.6, 0)) is Health.FAILED
    assert health(w, "nav", 2.6) is Health.SILENT
    assert "no heartbeat for 1.0 s (heartbeat_timeout 1 s)" in w.verdict("nav", 2.6).detail


def test_starting_then_never_heard_past_the_grace() -> None:
    """Not heard since start: STARTING within start_grace, NEVER_HEARD after; age is None."""
    w = two()
    assert [(v.component, v.health, v.age) for v in w.verdicts(1.9)] == [
        ("nav", Health.STARTING, None), ("bat", Health.STARTING, None)]
    assert [v.health for v in w.verdicts(2.0)] == [Health.NEVER_HEARD, Health.NEVER_HEARD]


def test_components_are_judged_independently() -> None:
    """Each component has its own heartbeat_timeout; one silent does not affect another."""
    w = two()
    w.heard("nav", H, "", 1.0)
    w.heard("bat", H, "", 1.0)
    assert [v.health for v in w.verdicts(1.5)] == [Health.ALIVE, Health.SILENT]  # bat's timeout is 0.5 s
    assert kinds(w.due_restarts(1.5)) == [("bat", LIFECYCLE, 1)]


def test_an_unknown_level_is_a_general_failure() -> None:
    """A status level outside StatusLevel (untrusted input) counts as GENERAL_FAILURE, noted in msg."""
    w = watch()
    w.heard("nav", 7, "odd", 0.0)
    v = w.verdict("nav", 0.1)
    assert v.health is Health.FAILED and v.level is StatusLevel.GENERAL_FAILURE
    assert v.msg == "unknown status level 7; odd"


# --- the restart policy ---------------------------------------------------------------------

def test_silence_gives_a_lifecycle_restart_then_a_respawn() -> None:
    """SILENT: a lifecycle restart at once; not ALIVE by its deadline: a respawn; then respawns with back-off."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    assert w.due_restarts(1.9) == []
    (first,) = w.due_restarts(2.0)
    assert (first.kind, first.attempt) == (LIFECYCLE, 1) and "no heartbeat for 1.0 s" in first.reason
    assert w.due_restarts(2.5) == []          # the lifecycle restart has 1 s to help
    (second,) = w.due_restarts(3.0)
    assert (second.kind, second.attempt) == (RESPAWN, 2)
    assert w.due_restarts(4.9) == []          # the respawn has 2 s
    (third,) = w.due_restarts(5.0)             # back-off 1 s (< deadline): due at the deadline
    assert (third.kind, third.attempt) == (RESPAWN, 3)
    assert w.due_restarts(7.0) == []          # budget of 3 spent: gave up
    v = w.verdict("nav", 7.0)
    assert v.gave_up and v.restarts == 3 and v.attempts == 3 and "gave up after 3 restart(s)" in v.detail
    assert w.due_restarts(100.0) == []


def test_a_restart_that_helps_ends_the_escalation() -> None:
    """ALIVE again before the deadline: no next restart; trouble again before the stable period: a respawn."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    assert kinds(w.due_restarts(2.0)) == [("nav", LIFECYCLE, 1)]
    beat(w, "nav", 2.5, 4.0)
    assert w.due_restarts(3.0) == [] and w.due_restarts(4.0) == []
    assert kinds(w.due_restarts(5.0)) == [("nav", RESPAWN, 2)]  # silent again at 5.0, 2.5 s after recovering


def test_a_stable_period_resets_the_episode_and_a_give_up() -> None:
    """ALIVE without a break for stable_after forgets the count: the next trouble starts with a lifecycle restart."""
    w = watch(attrs.evolve(POLICY, max_retries=1))
    beat(w, "nav", 0.0, 1.0)
    assert kinds(w.due_restarts(2.0)) == [("nav", LIFECYCLE, 1)]
    assert w.due_restarts(3.0) == [] and w.verdict("nav", 3.0).gave_up
    beat(w, "nav", 4.0, 8.75)
    assert w.verdict("nav", 8.75).gave_up      # ALIVE 4.75 s: not yet stable
    beat(w, "nav", 9.0, 9.0)
    v = w.verdict("nav", 9.0)
    assert not v.gave_up and v.attempts == 0 and v.restarts == 1
    assert kinds(w.due_restarts(10.0)) == [("nav", LIFECYCLE, 1)]


def test_a_gap_in_heartbeats_breaks_the_stable_period() -> None:
    """A silence inside the stable period restarts it (heartbeats must be unbroken)."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    w.due_restarts(2.0)
    beat(w, "nav", 2.5, 5.0)
    beat(w, "nav", 6.5, 10.0)  # a 1.5 s gap (silent from 6.0 to 6.5), which nobody looked at
    assert w.verdict("nav", 10.0).attempts == 1  # ALIVE since 6.5 only, not since 2.5
    beat(w, "nav", 10.25, 11.5)
    assert w.verdict("nav", 11.5).attempts == 0


def test_a_failed_restart_is_judged_at_once_after_its_back_off() -> None:
    """restart_done(False): the next restart comes without waiting for the deadline, but after the back-off."""
    w = watch(attrs.evolve(POLICY, lifecycle_deadline=10.0))
    beat(w, "nav", 0.0, 1.0)
    (first,) = w.due_restarts(2.0)
    w.restart_done(first, False, 2.1)
    assert w.due_restarts(2.4) == []          # back-off 0.5 s after restart 1
    assert kinds(w.due_restarts(2.5)) == [("nav", RESPAWN, 2)]


def test_a_successful_restart_must_still_show_alive() -> None:
    """restart_done(True) is not enough: not ALIVE at the deadline gives the next restart."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    (first,) = w.due_restarts(2.0)
    w.restart_done(first, True, 2.2)
    assert kinds(w.due_restarts(3.0)) == [("nav", RESPAWN, 2)]


def test_an_older_restart_outcome_is_ignored() -> None:
    """A late failure report of restart 1 does not cut short the deadline of restart 2."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    (first,) = w.due_restarts(2.0)
    w.due_restarts(3.0)
    w.restart_done(first, False, 3.1)
    assert w.due_restarts(4.0) == []
    assert kinds(w.due_restarts(5.0)) == [("nav", RESPAWN, 3)]


def test_back_off_longer_than_the_deadline_delays_the_next_restart() -> None:
    """Restart k+1 waits backoff.delay(k) after restart k even past the deadline; the reason is kept meanwhile."""
    w = watch(attrs.evolve(POLICY, backoff=Backoff(initial=3.0, factor=1.0, max_delay=3.0)))
    beat(w, "nav", 0.0, 1.0)
    w.due_restarts(2.0)
    w.heard("nav", FAIL, "still broken", 2.5)  # heard, failing, but not for failure_timeout yet
    beat(w, "nav", 2.75, 4.75, FAIL)
    assert w.due_restarts(3.0) == []           # deadline passed, not ALIVE, but back-off until 5.0
    (second,) = w.due_restarts(5.0)
    assert second.kind is RESPAWN and second.reason.startswith("failed after the lifecycle restart")


def test_a_lasting_failure_gives_a_restart_after_failure_timeout() -> None:
    """FAILED without a break for failure_timeout is trouble; a HEALTHY heartbeat restarts that wait."""
    w = watch()
    beat(w, "nav", 0.0, 2.0, FAIL)
    w.heard("nav", H, "", 2.25)
    beat(w, "nav", 2.5, 5.25, FAIL)
    assert w.due_restarts(5.25) == []          # failing since 2.5 only
    beat(w, "nav", 5.5, 5.5, FAIL)
    (restart,) = w.due_restarts(5.5)
    assert restart.kind is LIFECYCLE and "reports FAILURE_COMPONENT_LEVEL for 3.0 s: broken" in restart.reason


def test_no_failure_timeout_leaves_failures_to_the_fallbacks() -> None:
    """failure_timeout=None: a reported failure never gives a restart; silence still does."""
    w = watch(attrs.evolve(POLICY, failure_timeout=None))
    beat(w, "nav", 0.0, 60.0, FAIL)
    assert w.due_restarts(60.0) == []
    assert kinds(w.due_restarts(61.0)) == [("nav", LIFECYCLE, 1)]


def test_never_heard_gives_restarts() -> None:
    """A component not heard past start_grace is in trouble like a silent one."""
    w = two()
    beat(w, "bat", 0.0, 10.0, period=0.125)
    assert w.due_restarts(1.9) == []
    (restart,) = w.due_restarts(2.0)
    assert restart.component == "nav" and "not heard in 2.0 s since start" in restart.reason


def test_without_respawn_lifecycle_restarts_repeat() -> None:
    """respawn=False (one process): every restart is a lifecycle restart."""
    w = watch(attrs.evolve(POLICY, respawn=False))
    beat(w, "nav", 0.0, 1.0)
    got = [r for t in (2.0, 3.0, 4.0, 5.0, 6.0) for r in w.due_restarts(t)]
    assert kinds(got) == [("nav", LIFECYCLE, 1), ("nav", LIFECYCLE, 2), ("nav", LIFECYCLE, 3)]


def test_stopped_is_never_restarted_and_started_gives_the_grace_again() -> None:
    """stopped(): STOPPED, no restarts; started(): STARTING again within the grace, then the usual rules."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    w.stopped("nav")
    assert health(w, "nav", 50.0) is Health.STOPPED and w.due_restarts(50.0) == []
    w.started("nav", 50.0)
    v = w.verdict("nav", 51.0)
    assert v.health is Health.STARTING and v.age is None
    assert kinds(w.due_restarts(52.0)) == [("nav", LIFECYCLE, 1)]


def test_wake_at_points_at_the_next_change() -> None:
    """wake_at(now): the next silence, grace, deadline or stable-period end after now."""
    w = HealthWatch({"nav": 1.0}, started_at=0.0, policy=POLICY)
    assert w.wake_at(0.0) == 2.0               # end of the start grace
    w.heard("nav", H, "", 0.5)
    assert w.wake_at(0.5) == 1.5               # silent at 1.5
    assert w.due_restarts(1.5) != []
    assert w.wake_at(1.5) == 2.0               # the back-off (0.5 s) ends
    w.heard("nav", H, "", 1.75)
    assert w.wake_at(2.0) == 2.5               # the lifecycle deadline (1.5 + 1.0) and the silence (1.75 + 1.0 > 2.5)
    w.stopped("nav")
    assert w.wake_at(3.0) is None


def test_wake_at_sees_every_silence_in_time() -> None:
    """A Monitor that looks only at wake_at() finds a silence at the moment it starts."""
    w = HealthWatch({"nav": 0.4}, started_at=0.0, policy=POLICY)
    beat(w, "nav", 0.0, 1.0, period=0.125)
    now = 1.0
    seen: list[float] = []
    while (at := w.wake_at(now)) is not None and at < 3.0:
        now = at
        seen += [now for _ in w.due_restarts(now)]
    assert seen[0] == 1.4


# --- refusals -------------------------------------------------------------------------------

def test_unknown_component_is_refused_by_name() -> None:
    """A status from a component not watched is an UnknownComponent naming both sides; nothing changes."""
    w = two()
    with pytest.raises(UnknownComponent, match=r"component 'ghost' is not watched; watched: nav, bat") as err:
        w.heard("ghost", H, "", 0.0)
    assert isinstance(err.value, SugarError) and isinstance(err.value, LookupError)
    assert [v.health for v in w.verdicts(0.0)] == [Health.STARTING, Health.STARTING]


@pytest.mark.parametrize(("components", "fragment"), [
    ({"nav": 0}, "component 'nav': heartbeat_timeout must be a finite number of seconds > 0, got 0"),
    ({"nav": math.inf}, "component 'nav': heartbeat_timeout"),
    ({"nav": True}, "component 'nav': heartbeat_timeout"),
    ({"": 1.0}, "a component name must be a non-empty string"),
])
def test_bad_components_are_refused(components: dict[str, float], fragment: str) -> None:
    """A bad heartbeat_timeout or name is an InvalidConfig naming the component."""
    with pytest.raises(InvalidConfig, match=fragment):
        HealthWatch(components, started_at=0.0)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"start_grace": 0}, "RestartPolicy.start_grace must be a finite number of seconds > 0, got 0"),
    ({"failure_timeout": -1.0}, "RestartPolicy.failure_timeout"),
    ({"stable_after": math.nan}, "RestartPolicy.stable_after"),
    ({"max_retries": -1}, "RestartPolicy.max_retries must be an int >= 0 or None"),
    ({"max_retries": 1.5}, "RestartPolicy.max_retries"),
])
def test_bad_policy_is_refused(kwargs: dict[str, object], fragment: str) -> None:
    """A RestartPolicy field outside its domain is an InvalidConfig naming the field."""
    with pytest.raises(InvalidConfig, match=fragment):
        RestartPolicy(**kwargs)  # type: ignore[arg-type]



def test_a_process_started_during_a_restarts_judging_window_gets_its_own_grace() -> None:
    """A lifecycle restart is under judgement (deadline 1 s) when the Launcher starts a new process (a crash
    respawned): that restart's verdict is dropped, and the new process is not "unhelped" while STARTING:
    no respawn is asked within its start grace; past it, never heard, the next restart is due."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    assert kinds(w.due_restarts(2.0)) == [("nav", LIFECYCLE, 1)]  # silent: judged at 3.0
    w.started("nav", 2.5)
    assert [r for t in (3.0, 3.5, 4.0, 4.49) for r in w.due_restarts(t)] == []  # its grace: until 4.5
    assert health(w, "nav", 4.49) is Health.STARTING
    assert kinds(w.due_restarts(4.5)) == [("nav", RESPAWN, 2)]  # the episode went on


def test_a_start_announced_again_before_it_was_heard_does_not_extend_the_grace() -> None:
    """started() twice with no heartbeat between (a crash loop, or a spoofed announcement): the second does
    not move the grace; a heartbeat, then silence, then started() gives a grace again."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    w.started("nav", 3.0)
    w.started("nav", 4.5)
    assert health(w, "nav", 4.99) is Health.STARTING and health(w, "nav", 5.0) is Health.NEVER_HEARD
    w.heard("nav", H, "", 5.5)
    w.started("nav", 9.0)
    assert health(w, "nav", 10.9) is Health.STARTING
