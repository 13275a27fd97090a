"""The Launcher's process-level recovery records and its watch of the Monitor's heartbeat, pure, time passed in."""

from __future__ import annotations

from ros_sugar_monitor._monitor_watch import MonitorWatch
from ros_sugar_monitor._process_episodes import ProcessEpisodes


def test_a_crash_loop_is_one_episode_with_an_attempt_per_respawn_then_given_up() -> None:
    """Crash, respawn (attempt 1), crash (attempt 1 failed), respawn (attempt 2), crash, give up: one episode,
    source launcher, closed gave_up with both attempts failed; the next crash opens episode 2."""
    episodes = ProcessEpisodes()
    first = episodes.crashed("driver", "process exited with 1", 0.0, "driver-1-a", wall=100.0)
    assert (first.source, first.episode, first.state, first.closed, first.instance_id) == (
        "launcher", 1, "recovering", False, "driver-1-a")
    assert episodes.respawning("driver", 0.5, "driver-2-b") is first and first.last is not None
    assert first.last.action == "respawn" and first.last.outcome == "running" and first.instance_id == "driver-2-b"
    assert episodes.crashed("driver", "process exited with 1", 0.7, "driver-2-b") is first
    episodes.respawning("driver", 1.7, "driver-3-c")
    episodes.crashed("driver", "process exited with 1", 1.8, "driver-3-c")
    done = episodes.gave_up("driver", 1.8, "3 crashes in a row")
    assert done is first and done.closed and done.state == "gave_up" and done.detail == "3 crashes in a row"
    assert [a.outcome for a in done.attempts] == ["failed", "failed"]
    assert episodes.open("driver") is None
    assert episodes.crashed("driver", "process exited with 0", 50.0).episode == 2


def test_a_respawn_that_holds_closes_the_episode_recovered() -> None:
    """Crash, respawn, up (verifying), a stable run: the attempt verified, the episode closed recovered; an up()
    with no open episode (a first bring-up) is no record."""
    episodes = ProcessEpisodes()
    assert episodes.up("nav", 0.0) is None and episodes.respawning("nav", 0.0, "x") is None
    episodes.crashed("nav", "respawn requested", 1.0, "nav-1-a")
    episodes.respawning("nav", 1.0, "nav-2-b")
    record = episodes.up("nav", 2.0)
    assert record is not None and record.state == "verifying" and record.last is not None
    assert record.last.outcome == "verifying" and record.last.duration == 1.0
    closed = episodes.recovered("nav", 12.0, "ran 10 s")
    assert closed is record and closed.closed and closed.state == "recovered"
    assert [a.outcome for a in closed.attempts] == ["verified"]
    msg = closed.to_msg()
    assert msg.source == "launcher" and msg.closed and msg.attempts[0].outcome == "verified"


def test_open_episodes_are_cancelled_when_the_launcher_stops() -> None:
    """stop(): each open episode is closed cancelled (its running attempt too)."""
    episodes = ProcessEpisodes()
    episodes.crashed("a", "process exited with 1", 0.0)
    episodes.respawning("a", 0.5, "a-2")
    [record] = episodes.cancelled(1.0)
    assert record.closed and record.state == "cancelled" and record.last is not None
    assert record.last.outcome == "cancelled" and episodes.open("a") is None


def test_monitor_watch_judges_only_the_expected_instance_after_its_first_heartbeat() -> None:
    """Not judged before its first heartbeat; a heartbeat of another instance does not count; silent once no
    heartbeat of it came for the timeout; a new instance starts unjudged again."""
    watch = MonitorWatch(3.0)
    assert watch.heard("m-1", 0.0) is False and watch.deadline() is None  # nothing expected yet
    watch.expect("m-1", 0.0)
    assert watch.silent(100.0) is None and watch.unheard_since() == 0.0
    assert watch.heard("m-1", 1.0) is True and watch.heard("m-1", 1.2) is False
    assert watch.deadline() == 4.2 and watch.silent(4.19) is None and watch.silent(4.2) == 3.0
    assert watch.heard("m-0", 4.0) is False and watch.ignored == 1 and watch.deadline() == 4.2  # stale instance
    assert watch.heard("", 4.1) is False and watch.deadline() == 4.1 + 3.0  # no id: counts
    watch.expect("m-2", 10.0)
    assert watch.silent(1000.0) is None and watch.unheard_since() == 10.0
    watch.forget()
    assert watch.heard("m-2", 11.0) is False and watch.silent(1e9) is None
