"""ClockWatch (pure: ROS and wall times passed in) and StepLoop paced on a clock the test moves (a thread, no ROS)."""

from __future__ import annotations

import threading

import pytest

from ros_sugar.core.clock_watch import ClockWatch
from ros_sugar.core.step_loop import StepLoop
from ros_sugar.errors import InvalidConfig


def test_recipe_time_never_goes_back_and_counts_on_from_a_jump() -> None:
    """A ROS clock stepping back (a simulator reset) leaves recipe time where it was; the ROS seconds after the
    jump are counted from there, so a duration across the jump is the ROS time that passed."""
    w = ClockWatch()
    assert w.recipe_time(100.0) == 100.0
    assert w.recipe_time(100.25) == 100.25
    assert w.recipe_time(10.0) == 100.25  # read before the jump is told: where recipe time was
    w.jumped_back(90.5, 10.0, wall=0.0)  # from 100.5, unread: its 0.25 s count
    assert w.recipe_time(10.0) == 100.5
    assert w.recipe_time(10.25) == 100.75
    w.clock_changed(1.7e9)  # use_sim_time off: the system clock, from where recipe time was
    assert w.recipe_time(1.7e9 + 1.0) == pytest.approx(101.75)


def test_a_jump_back_is_one_warning_per_episode_and_warn_in_the_status_for_a_while() -> None:
    w = ClockWatch(jump_episode=5.0)
    line = w.jumped_back(90.0, 10.0, wall=1.0)
    assert line is not None and line.level == "warning" and "jumped back 90.000 s, to 10.000 s" in line.text
    assert w.jumped_back(5.0, 5.0, wall=3.0) is None  # the same episode: counted, no line
    level, message, values = w.status(6.0, wall=4.0, sim=True)
    assert level == "WARN" and "jumped back" in message and values["jumps_back"] == 2
    assert w.status(12.0, wall=8.5, sim=True)[0] == "OK"  # 5 s after the last jump
    again = w.jumped_back(1.0, 11.0, wall=20.0)
    assert again is not None and w.jump_episodes == 2


def test_a_stopped_clock_is_one_warning_then_one_line_when_it_moves_again() -> None:
    w = ClockWatch(stopped_after=2.0)
    assert w.check(50.0, wall=0.0, sim=True) is None
    assert w.check(50.0, wall=1.9, sim=True) is None
    line = w.check(50.0, wall=2.0, sim=True)
    assert line is not None and line.level == "warning" and "/clock stopped at 50.000 s" in line.text
    assert w.check(50.0, wall=3.0, sim=True) is None  # once per episode
    assert w.status(50.0, wall=3.5, sim=True)[0] == "WARN"
    back = w.check(50.1, wall=4.0, sim=True)
    assert back is not None and back.level == "info" and "after 4.0 s stopped" in back.text
    assert w.status(50.2, wall=4.5, sim=True)[0] == "OK"
    assert w.check(50.1, wall=5.9, sim=True) is None
    assert w.check(50.1, wall=6.0, sim=True) is not None and w.stops == 2  # a second episode


def test_no_clock_at_all_with_sim_time_is_said_so_and_the_system_clock_never_stops() -> None:
    w = ClockWatch(stopped_after=1.0)
    assert w.check(0.0, wall=0.0, sim=True) is None
    line = w.check(0.0, wall=1.0, sim=True)
    assert line is not None and "no /clock has come for 1.0 s" in line.text
    off = w.check(1.7e9, wall=2.0, sim=False)
    assert off is not None and off.level == "info"
    assert w.check(1.7e9, wall=9.0, sim=False) is None
    assert w.status(1.7e9, wall=9.0, sim=False)[0] == "OK"


def test_the_status_measures_the_clock_rate() -> None:
    w = ClockWatch()
    w.status(100.0, wall=0.0, sim=True)
    assert w.status(100.5, wall=5.0, sim=True)[2]["ros_s_per_wall_s"] == "0.100"


@pytest.mark.parametrize("field", ["stopped_after", "jump_episode"])
def test_bad_windows_are_refused_naming_the_field(field: str) -> None:
    with pytest.raises(InvalidConfig, match=field):
        ClockWatch(**{field: 0.0})


class _Clock:
    """A clock the test moves."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_step_loop_paces_on_its_clock_and_a_poke_makes_it_re_read() -> None:
    """With a clock that stands still the next step waits; poked short of the period it waits on; moved to the
    period and poked, the step runs at once (not a wall period later: the period here is 5 s)."""
    clock, steps = _Clock(), threading.Semaphore(0)
    loop = StepLoop(steps.release, rate=0.2, name="paced", clock=clock)
    loop.start()
    try:
        assert steps.acquire(timeout=5.0)  # the first step at once
        assert not steps.acquire(timeout=0.2)  # the clock stands still: the next is 5 clock-seconds away
        clock.t = 2.5
        loop.poke()
        assert not steps.acquire(timeout=0.2)  # woken, re-read: still 2.5 clock-seconds to wait
        clock.t = 5.0
        loop.poke()
        assert steps.acquire(timeout=1.0)
    finally:
        loop.close()
