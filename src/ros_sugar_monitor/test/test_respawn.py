"""The respawn policy as a pure state machine, driven with a fake clock."""

from __future__ import annotations

import math

import pytest

from ros_sugar.core import Backoff
from ros_sugar.errors import InvalidConfig
from ros_sugar_monitor import Launcher
from ros_sugar_monitor.processes import Respawn, RespawnPolicy, RespawnState
from ros_sugar_monitor.recipe_params import InvalidRecipe

POLICY = RespawnPolicy(max_retries=3, backoff=Backoff(initial=1.0, factor=2.0, max_delay=3.0), stable_after=10.0)


def _crash_and_respawn(respawn: Respawn, now: float, run_for: float = 0.5) -> float:
    """Run for `run_for` s from `now`, crash, and respawn at the due time; returns that time."""
    at = respawn.exited(1, now + run_for)
    assert at is not None
    assert not respawn.due(math.nextafter(at, -math.inf)) and respawn.due(at)
    respawn.started(at)
    return at


def test_crashes_back_off_then_give_up() -> None:
    """Crash k waits backoff.delay(k) (1, 2, then capped at 3 s); crash max_retries+1 gives up for good."""
    respawn, now = Respawn(POLICY), 0.0
    respawn.started(now)
    delays = []
    for _ in range(3):
        crash = now + 0.5
        now = _crash_and_respawn(respawn, now)
        delays.append(now - crash)
    assert delays == [1.0, 2.0, 3.0]
    assert respawn.respawns == 3 and respawn.crashes == 3
    assert respawn.exited(-11, now + 0.5) is None  # the 4th crash in a row
    assert respawn.gave_up and respawn.state is RespawnState.GAVE_UP and respawn.respawn_at is None
    assert not any(respawn.due(now + t) for t in (0.0, 1.0, 100.0, 1e9))


def test_a_run_that_lasted_resets_the_count() -> None:
    """A run of at least stable_after seconds counts as recovered: the next crash waits the first delay."""
    respawn = Respawn(POLICY)
    respawn.started(0.0)
    now = _crash_and_respawn(respawn, 0.0)
    now = _crash_and_respawn(respawn, now)
    assert respawn.crashes == 2
    at = respawn.exited(1, now + 10.0)  # lasted exactly stable_after
    assert at == now + 10.0 + 1.0 and respawn.crashes == 1
    respawn.started(at)
    assert respawn.exited(1, at + 9.99) == at + 9.99 + 2.0 and respawn.crashes == 2  # just short of stable


def test_an_exit_nobody_asked_for_is_a_crash_even_with_code_0() -> None:
    """Exit code 0 the caller did not ask for (an outside SIGTERM ends a ROS node with 0) is a crash: respawned
    after the back-off, counted in the budget; only stopped() ends a process for good."""
    respawn = Respawn(POLICY)
    respawn.started(0.0)
    assert respawn.exited(0, 1.0) == 2.0 and respawn.crashes == 1 and respawn.state is RespawnState.WAITING
    respawn.started(2.0)
    respawn.stopped()
    assert respawn.state is RespawnState.FINISHED and not respawn.due(1e9)


def test_a_crash_loop_backs_off_more_each_time_and_settles_only_after_a_stable_run() -> None:
    """Runs of 0.1 s that crash: each wait longer than the one before (to the cap); stable_at is the end of a
    run of stable_after; settled() then resets the count once, and the next crash waits the first delay."""
    policy = RespawnPolicy(max_retries=None, backoff=Backoff(initial=0.5, factor=2.0, max_delay=4.0), stable_after=5.0)
    respawn, now = Respawn(policy), 0.0
    respawn.started(now)
    assert respawn.stable_at is None  # no crash counted: nothing to settle
    waits = []
    for _ in range(6):
        crash = now + 0.1
        now = _crash_and_respawn(respawn, now, run_for=0.1)
        waits.append(now - crash)
    assert waits == pytest.approx([0.5, 1.0, 2.0, 4.0, 4.0, 4.0]) and respawn.crashes == 6
    assert respawn.stable_at == now + 5.0
    assert not respawn.settled(now + 4.99) and respawn.crashes == 6
    assert respawn.settled(now + 5.0) and respawn.crashes == 0 and respawn.stable_at is None
    assert not respawn.settled(now + 6.0)  # once
    assert respawn.exited(1, now + 7.0) == now + 7.0 + 0.5


def test_stopped_on_purpose_cancels_a_pending_respawn() -> None:
    """stopped() while waiting for a respawn: it never becomes due."""
    respawn = Respawn(POLICY)
    respawn.started(0.0)
    at = respawn.exited(1, 1.0)
    assert at is not None
    respawn.stopped()
    assert respawn.state is RespawnState.FINISHED and not respawn.due(at) and not respawn.due(1e9)


def test_forever_keeps_respawning_at_the_capped_delay() -> None:
    """max_retries=None never gives up; the delay stays at max_delay."""
    respawn, now = Respawn(RespawnPolicy(max_retries=None, backoff=POLICY.backoff)), 0.0
    respawn.started(now)
    for _ in range(50):
        now = _crash_and_respawn(respawn, now)
    assert respawn.respawns == 50 and not respawn.gave_up
    assert respawn.exited(1, now + 0.5) == now + 0.5 + 3.0


def test_zero_retries_gives_up_on_the_first_crash() -> None:
    """max_retries=0: a crash is final."""
    respawn = Respawn(RespawnPolicy(max_retries=0))
    respawn.started(0.0)
    assert respawn.exited(1, 1.0) is None and respawn.gave_up


def test_exit_reported_when_not_running_is_an_error() -> None:
    """exited() before started(), or twice, raises instead of corrupting the count."""
    respawn = Respawn(POLICY)
    with pytest.raises(RuntimeError, match="state idle"):
        respawn.exited(1, 0.0)
    respawn.started(0.0)
    respawn.exited(1, 1.0)
    with pytest.raises(RuntimeError, match="state waiting"):
        respawn.exited(1, 1.5)
    assert respawn.crashes == 1


def test_first_start_is_not_a_respawn() -> None:
    """started() from idle counts no respawn; not due before any crash."""
    respawn = Respawn()
    assert respawn.state is RespawnState.IDLE and not respawn.due(0.0)
    respawn.started(0.0)
    assert respawn.respawns == 0 and not respawn.due(1e9)
    assert respawn.exited(1, 0.5) == 0.5 + respawn.policy.backoff.delay(1)  # it was running


@pytest.mark.parametrize("kwargs", [
    {"max_retries": -1}, {"max_retries": True}, {"max_retries": 1.5}, {"max_retries": "3"},
    {"stable_after": -1.0}, {"stable_after": math.nan}, {"stable_after": math.inf}, {"stable_after": "10"},
    {"backoff": 1.0},
])
def test_invalid_policy_is_refused(kwargs: dict[str, object]) -> None:
    """A policy outside its domain raises an InvalidConfig at construction, naming the field; through
    Launcher.on_process_fail, an InvalidRecipe (a SugarError, not attrs' TypeError)."""
    with pytest.raises(InvalidConfig, match=next(iter(kwargs))):
        RespawnPolicy(**kwargs)  # type: ignore[arg-type]
    with pytest.raises(InvalidRecipe, match=rf"^Launcher.on_process_fail: RespawnPolicy.{next(iter(kwargs))}"):
        Launcher().on_process_fail(**kwargs)


def test_requested_respawns_count_like_crashes_in_a_row() -> None:
    """A requested respawn of a running process is allowed up to max_retries in a row (with crashes), then
    refused; a run that lasted resets the count; nothing is allowed of a process that is not running."""
    respawn = Respawn(POLICY)
    assert not respawn.requested(0.0)  # not started
    respawn.started(0.0)
    assert respawn.requested(1.0) and respawn.crashes == 1 and respawn.respawns == 1
    respawn.started(1.0)
    now = _crash_and_respawn(respawn, 1.0)  # crash 2
    assert respawn.requested(now + 0.5) and respawn.crashes == 3
    respawn.started(now + 0.5)
    assert not respawn.requested(now + 1.0) and respawn.crashes == 3 and respawn.state is RespawnState.RUNNING
    assert respawn.requested(now + 0.5 + 10.0) and respawn.crashes == 1  # that run lasted stable_after
    respawn.stopped()
    assert not respawn.requested(1e9)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"monitor_heartbeat_timeout": 0}, "monitor_heartbeat_timeout"),
    ({"monitor_heartbeat_timeout": -1.0}, "monitor_heartbeat_timeout"),
    ({"monitor_heartbeat_timeout": math.nan}, "monitor_heartbeat_timeout"),
    ({"monitor_heartbeat_timeout": math.inf}, "monitor_heartbeat_timeout"),
    ({"monitor_heartbeat_timeout": "3"}, "monitor_heartbeat_timeout"),
    ({"on_monitor_fail": "restart"}, "on_monitor_fail"),
    ({"on_monitor_fail": None}, "on_monitor_fail"),
])
def test_invalid_monitor_supervision_is_refused(kwargs: dict[str, object], field: str) -> None:
    """A heartbeat timeout that is no finite number of seconds > 0, or an unknown on_monitor_fail: InvalidRecipe
    naming the field, at construction (before anything starts)."""
    with pytest.raises(InvalidRecipe, match=rf"^Launcher: {field} must be"):
        Launcher(**kwargs)


def test_an_on_giveup_that_is_neither_an_action_nor_callable_is_refused() -> None:
    """on_process_fail(on_giveup=...) takes an Action or a callable; anything else: InvalidRecipe naming it, and
    the policy in place is kept."""
    launcher = Launcher()
    with pytest.raises(InvalidRecipe, match=r"^Launcher.on_process_fail: on_giveup must be an Action or a callable"):
        launcher.on_process_fail(max_retries=1, on_giveup="shutdown")
    assert launcher.recipe.process_policy.max_retries == 3 and launcher.recipe.giveup is None
