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


def test_healthy_but_not_active_is_inactive_past_the_grace() -> None:
    """The health is the heartbeat and the lifecycle state together: HEALTHY but unconfigured is STARTING
    within start_grace, INACTIVE (not ALIVE) after it, and no restart by itself (an outside stop is kept)."""
    w = watch()
    for t in (0.5, 1.0, 1.5, 1.75):
        w.heard("nav", H, "", t, lifecycle="unconfigured")
    v = w.verdict("nav", 1.9)
    assert (v.health, v.lifecycle) == (Health.STARTING, "unconfigured")
    assert "heartbeat HEALTHY but lifecycle unconfigured, not active" in v.detail
    w.heard("nav", H, "", 2.0, lifecycle="unconfigured")
    v = w.verdict("nav", 2.1)
    assert v.health is Health.INACTIVE and "lifecycle unconfigured, not active" in v.detail
    for k in range(112):  # inactive, heartbeating, for 28 s more
        w.heard("nav", H, "", 2.25 + k * 0.25, lifecycle="inactive")
        assert w.due_restarts(2.25 + k * 0.25) == []
    assert w.verdict("nav", 29.9).lifecycle == "inactive"
    w.heard("nav", H, "", 30.0, lifecycle="active")
    assert health(w, "nav", 30.1) is Health.ALIVE
    w.heard("nav", H, "", 30.2)  # a publisher that does not say its state: the heartbeat alone
    assert health(w, "nav", 30.3) is Health.ALIVE


def test_a_restart_that_leaves_it_inactive_did_not_help() -> None:
    """Within an episode the restarts aim at active: INACTIVE at the deadline gets the next restart, and
    inactive heartbeats never count toward the stable period that ends an episode."""
    w = watch()
    beat(w, "nav", 0.0, 1.0)
    assert kinds(w.due_restarts(2.0)) == [("nav", LIFECYCLE, 1)]
    for k in range(40):  # the restarted process heartbeats HEALTHY, but stays unconfigured
        w.heard("nav", H, "", 2.25 + k * 0.25, lifecycle="unconfigured")
    assert health(w, "nav", 3.0) is Health.INACTIVE
    (second,) = w.due_restarts(3.0)
    assert (second.kind, second.attempt) == (RESPAWN, 2) and "lifecycle unconfigured" in second.reason
    w.started("nav", 3.1, "nav-2")  # the new process: its start grace runs past the respawn's deadline (5.0)
    for k in range(12):
        w.heard("nav", H, "", 3.25 + k * 0.25, "nav-2", lifecycle="unconfigured")
    assert w.due_restarts(5.0) == [] and health(w, "nav", 5.0) is Health.STARTING
    (third,) = w.due_restarts(5.1)  # past the grace, still unconfigured: INACTIVE within the episode
    assert (third.kind, third.attempt) == (RESPAWN, 3) and "lifecycle unconfigured" in third.reason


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
    """FAILED heartbeats covering failure_timeout of the window is trouble: a restart at 3.0 s, not before."""
    w = watch()
    beat(w, "nav", 0.0, 2.75, FAIL)
    assert w.due_restarts(2.75) == [] and health(w, "nav", 2.75) is Health.FAILED
    beat(w, "nav", 3.0, 3.0, FAIL)
    (restart,) = w.due_restarts(3.0)
    assert restart.kind is LIFECYCLE
    assert restart.reason == ("failing 3.0 s of the last 6 s (failure_timeout 3 s), "
                              "last reported FAILURE_COMPONENT_LEVEL: broken")


def test_one_healthy_heartbeat_does_not_restart_the_failing_count() -> None:
    """The window's rule (red without it): a HEALTHY heartbeat between failures does not reset the count;
    2.25 s failing, one HEALTHY, 0.75 s failing again make 3.0 s of the last 6 s: a restart at 3.25."""
    w = watch()
    beat(w, "nav", 0.0, 2.0, FAIL)
    w.heard("nav", H, "", 2.25)
    beat(w, "nav", 2.5, 3.0, FAIL)
    assert w.due_restarts(3.0) == []           # 2.25 + 0.5 s
    beat(w, "nav", 3.25, 3.25, FAIL)
    assert kinds(w.due_restarts(3.25)) == [("nav", LIFECYCLE, 1)]


def flap(w: HealthWatch, start: float, stop: float, failing: float = 0.8, period: float = 0.2,
         cycle: float = 1.0) -> list[tuple[float, Restart]]:
    """Heartbeats of a component failing `failing` of every `cycle` (HEALTHY the rest) from `start` to
    `stop`, every `period`; the restarts due at each heartbeat, with their times (a restart does not fix it)."""
    given = []
    for k in range(round((stop - start) / period) + 1):
        now = start + k * period
        phase = (now - start) % cycle
        fails = phase < failing - 1e-9 and not math.isclose(phase, cycle)
        w.heard("nav", FAIL if fails else H, "broken" if fails else "", now)
        given += [(now, r) for r in w.due_restarts(now)]
    return given


def test_a_flapping_component_is_restarted() -> None:
    """Failing 80% of the time, a HEALTHY heartbeat every second: FAILED over the window, restarted once
    failure_timeout (3 s) of failing time is reached: at 3.6 s (3 cycles of 0.8 s, then 0.6 s)."""
    w = watch(attrs.evolve(POLICY, max_retries=None))
    given = flap(w, 0.0, 3.6)
    assert [(round(t, 6), r.kind, r.attempt) for t, r in given] == [(3.6, LIFECYCLE, 1)]
    assert "failing 3.0 s of the last 6 s" in given[0][1].reason


def test_a_flapping_component_past_its_budget_is_given_up_and_says_why() -> None:
    """A flapping component that restarts do not fix: restarts until max_retries, then gave_up, its detail
    saying it gave up and why; no restart after that, whatever it does between the failures."""
    w = watch()
    given = flap(w, 0.0, 30.0)
    assert [r.attempt for _, r in given] == [1, 2, 3]
    v = w.verdict("nav", 30.0)
    assert v.gave_up and v.restarts == 3 and v.health is Health.FAILED
    assert "gave up after 3 restart(s), in trouble still: failing" in v.detail, v.detail


def test_an_occasional_short_failure_is_not_restarted() -> None:
    """Failing 0.6 s (10% of the 6 s window) every 6 s for a minute: never trouble, ALIVE between them."""
    w = watch()
    given = flap(w, 0.0, 60.0, failing=0.6, cycle=6.0)
    assert given == [] and health(w, "nav", 60.2) in (Health.ALIVE, Health.FAILED)
    w.heard("nav", H, "", 60.8)
    assert health(w, "nav", 60.8) is Health.ALIVE


def test_failing_over_the_window_has_hysteresis() -> None:
    """Judged failing at failure_timeout (3 s), it stays FAILED on HEALTHY heartbeats until its failing
    time in the window is below half of it (1.5 s); below the threshold it never became failing."""
    w = watch(attrs.evolve(POLICY, max_retries=0))  # no restart resets the window
    beat(w, "nav", 0.0, 2.75, FAIL)
    w.heard("nav", H, "", 3.0)                  # 3.0 s failing: judged failing
    beat(w, "nav", 3.25, 7.25)
    assert w.verdict("nav", 3.0).health is Health.FAILED
    assert health(w, "nav", 6.5) is Health.FAILED    # 2.5 s in [0.5, 6.5]: below 3, above 1.5
    assert "healthy heartbeats between failures" in w.verdict("nav", 6.5).detail
    assert health(w, "nav", 7.25) is Health.FAILED   # 1.75 s
    beat(w, "nav", 7.5, 7.75)
    assert health(w, "nav", 7.75) is Health.ALIVE    # 1.25 s: released
    other = watch(attrs.evolve(POLICY, max_retries=0))
    beat(other, "nav", 0.0, 2.5, FAIL)
    beat(other, "nav", 2.75, 5.0)
    assert health(other, "nav", 5.0) is Health.ALIVE  # 2.75 s at most: never judged failing


def test_a_restart_starts_the_window_anew() -> None:
    """After a restart the new run is judged by itself: the failing time before it does not count."""
    w = watch(attrs.evolve(POLICY, lifecycle_deadline=10.0))
    beat(w, "nav", 0.0, 3.0, FAIL)
    assert kinds(w.due_restarts(3.0)) == [("nav", LIFECYCLE, 1)]
    beat(w, "nav", 3.25, 4.0)
    beat(w, "nav", 4.25, 6.0, FAIL)
    assert w.verdict("nav", 6.0).health is Health.FAILED and w.verdict("nav", 6.0).attempts == 1
    assert "reports FAILURE_COMPONENT_LEVEL for 1.8 s" in w.verdict("nav", 6.0).detail  # not judged failing


def test_wake_at_finds_the_crossing_as_the_window_slides() -> None:
    """A Monitor that looks only at wake_at() restarts when failing time crosses failure_timeout, also
    when old failures slide out of the window meanwhile (failing [0, 2.5), again from 7.0: crosses at 10.0)."""
    w = HealthWatch({"nav": 20.0}, started_at=0.0, policy=POLICY)
    w.heard("nav", FAIL, "x", 0.0)
    w.heard("nav", H, "", 2.5)
    w.heard("nav", FAIL, "x", 7.0)
    now, seen = 7.0, list[float]()
    while not seen and (at := w.wake_at(now)) is not None and at < 20.0:
        now = at
        seen += [now for _ in w.due_restarts(now)]
    assert seen == [pytest.approx(10.0)]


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
    ({"failure_window": -1.0}, "RestartPolicy.failure_window must be a finite number of seconds > 0, got -1.0"),
    ({"failure_window": math.nan}, "RestartPolicy.failure_window"),
    ({"failure_window": math.inf}, "RestartPolicy.failure_window"),
    ({"failure_window": 0}, "RestartPolicy.failure_window"),
    ({"failure_window": 10.0}, r"RestartPolicy.failure_window must be at least failure_timeout \(30 s\), got 10.0"),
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


# --- process instances -------------------------------------------------------------------------

def test_a_healthy_status_of_another_instance_does_not_keep_a_silent_component_alive() -> None:
    """The instance the Launcher announced is the only one counted: HEALTHY statuses of another (stale,
    spoofed) are ignored (heard() says False), and the component is SILENT, then restarted."""
    w = watch()
    w.started("nav", 0.0, "nav-1-a")
    assert w.heard("nav", H, "", 0.5, "nav-1-a")
    for t in (1.0, 1.25, 1.5, 1.75):
        assert not w.heard("nav", H, "", t, "nav-0-stale")
    assert health(w, "nav", 1.5) is Health.SILENT
    assert kinds(w.due_restarts(1.75)) == [("nav", LIFECYCLE, 1)]


def test_the_first_instance_heard_is_adopted_and_a_new_start_replaces_it() -> None:
    """None announced: the first instance heard is the one counted; a status with no instance id counts;
    a start announced with a new id replaces the expected instance (the old one is ignored from then)."""
    w = watch()
    assert w.heard("nav", H, "", 0.5, "nav-1") and w.expected_instance("nav") == "nav-1"
    assert not w.heard("nav", FAIL, "spoof", 0.6, "other")
    assert w.heard("nav", H, "", 0.7, "")
    assert health(w, "nav", 0.8) is Health.ALIVE
    w.started("nav", 2.0, "nav-2")
    assert not w.heard("nav", H, "", 2.1, "nav-1")
    assert health(w, "nav", 2.1) is Health.STARTING
    assert w.heard("nav", H, "", 2.2, "nav-2") and health(w, "nav", 2.2) is Health.ALIVE


def test_a_start_announced_without_an_id_adopts_the_next_instance_heard() -> None:
    """A plain "<name>" start after the component was heard: the old instance is no longer expected; the
    first instance heard after it is adopted."""
    w = watch()
    w.heard("nav", H, "", 0.5, "nav-1")
    w.started("nav", 1.0)
    assert w.expected_instance("nav") == ""
    assert w.heard("nav", H, "", 1.2, "nav-2") and w.expected_instance("nav") == "nav-2"


# --- a Monitor that was not running ---------------------------------------------------------------

def test_resumed_discards_the_stale_view_and_gives_the_start_grace_again() -> None:
    """After resumed(now) (the Monitor was frozen 20 s), no component is SILENT on the stale view: every
    one not stopped is STARTING for start_grace, no restart is due, a pending judgement is dropped; the
    episode count and the expected instance are kept; heard again, ALIVE; never heard, the usual rules."""
    w = two()
    w.heard("nav", H, "", 0.5, "nav-1")
    w.heard("bat", H, "", 0.5)
    w.stopped("bat")
    assert kinds(w.due_restarts(1.5)) == [("nav", LIFECYCLE, 1)]   # a restart under judgement until 2.5
    w.resumed(21.5)                                                 # frozen from 1.5 to 21.5
    assert [v.health for v in w.verdicts(21.5)] == [Health.STARTING, Health.STOPPED]
    assert w.due_restarts(21.5) == [] and w.due_restarts(23.4) == []
    v = w.verdict("nav", 23.4)
    assert v.attempts == 1 and v.age is None and w.expected_instance("nav") == "nav-1"
    assert not w.heard("nav", H, "", 22.0, "stale")
    assert w.heard("nav", H, "", 22.0, "nav-1") and health(w, "nav", 22.5) is Health.ALIVE
    assert w.wake_at(22.5) == 23.0
    fresh = watch()
    fresh.resumed(5.0)
    assert health(fresh, "nav", 6.9) is Health.STARTING and kinds(fresh.due_restarts(7.0)) == [("nav", LIFECYCLE, 1)]
