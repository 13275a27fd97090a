"""The demo's verdict is a real one: its checks hold on a run as the recipe says, and each fails when the
robot does otherwise (pure: what a probe saw, made up here; no ROS graph)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from ros_sugar_examples.demo import CAMERA_GIVEUP
from ros_sugar_examples.harness import checks
from ros_sugar_examples.probe import Entry, Episode, Firing
from ros_sugar_examples.report import InvalidOutput, marks, output_dir


class Seen:
    """What a `Probe` holds after a run as the recipe says (multi-process)."""

    def __init__(self) -> None:
        self.firings = [
            _firing("mission", {"/demo/go.x": 10.0}, "navigator.navigate_to"),
            _firing("zone_entered", {"/odom.pose.pose.position.x": 3.05}, "log"),
            _firing("low_battery", {"/battery_level.data": 14.75}, "navigator.slow_down"),
            _firing("battery_critical", {"/battery_level.data": 9.75}, "log", "navigator.stop"),
        ]
        self.series = {"/cmd_vel": [(0.0, 0.0), (1.0, 1.0), (5.0, 0.3), (9.0, 0.0)]}
        self.levels = {"lidar_driver": ["HEALTHY", "ALGORITHM FAILURE", "HEALTHY", "COMPONENT FAILURE", "HEALTHY"]}
        self.logs = [
            ("lidar_driver", "lidar driver: reset #1 of the scan filter did not help"),
            ("lidar_driver", "lidar driver: reset #2 of the scan filter cleared the fault"),
            ("monitor", "component 'lidar_driver': lifecycle restart 'restart lidar_driver' succeeded (True)"),
            ("launcher", "launcher: component 'lidar_driver' exited with 3: respawn 1 of 3 in 0.50 s"),
            ("launcher", "launcher: respawned 'lidar_driver' (pid 42)"),
            ("launcher", "launcher: component 'lidar_driver' active (pid 42)"),
            ("camera", CAMERA_GIVEUP),
        ]
        self.episodes = [
            _episode("lidar_driver", ("reset_algorithm", "failed"), ("reset_algorithm", "verified"), state="recovered"),
            _episode("camera", *[("restart", "unverified")] * 3, ("shutdown", "unverified"), ("log", "succeeded"),
                     state="gave_up"),
        ]
        self.timeline = [
            Entry(3.0, "status", "lidar_driver status: COMPONENT FAILURE (step hung for 0.6 s)",
                  {"component": "lidar_driver", "level": "COMPONENT FAILURE"}),
            Entry(8.0, "status", "lidar_driver status: heard again after 2.0 s of silence",
                  {"component": "lidar_driver", "level": "HEALTHY", "silence_s": 2.0}),
        ]


def _firing(event: str, values: dict[str, Any], *actions: str) -> Firing:
    firing = Firing(event, (0, len(event)), values, 1.0)
    firing.actions = [(a, True, "succeeded (True)", 0.005) for a in actions]
    return firing


def _episode(component: str, *attempts: tuple[str, str], state: str, episode: int = 1) -> Episode:
    """A recovery episode of `component`'s own fallbacks; `state` final: closed."""
    closed = state in ("recovered", "gave_up", "cancelled")
    return Episode(component, "fallbacks", "i-1", episode, 10.0, state=state, closed=closed,
                   t_closed=11.0 if closed else None,
                   attempts=[(f"{component}.{a}" if a != "log" else a, o, 10.0 + i * 0.2, "")
                             for i, (a, o) in enumerate(attempts)])


def _verdicts(seen: Seen) -> dict[str, bool]:
    return {c.what: c.observe()[0] for c in checks(seen, multiprocessing=True)}  # type: ignore[arg-type]


def test_every_check_holds_on_a_run_as_the_recipe_says() -> None:
    """The made-up good run passes every check (so the failures below are each check's own)."""
    assert all(_verdicts(Seen()).values()), _verdicts(Seen())


def _twice(seen: Seen) -> None:
    seen.firings.append(_firing("low_battery", {"/battery_level.data": 14.5}, "navigator.slow_down"))


def _stop_failed(seen: Seen) -> None:
    seen.firings[3].actions[1] = ("navigator.stop", False, "timed out after 5s", 5.0)


def _late(seen: Seen) -> None:
    seen.firings[3].values = {"/battery_level.data": 9.5}


def _never_slowed(seen: Seen) -> None:
    seen.series["/cmd_vel"] = [(0.0, 0.0), (1.0, 1.0), (9.0, 0.0)]


def _second_respawn(seen: Seen) -> None:
    seen.logs.append(("launcher", "launcher: respawned 'lidar_driver' (pid 43)"))


def _not_reactivated(seen: Seen) -> None:
    seen.logs.remove(("launcher", "launcher: component 'lidar_driver' active (pid 42)"))


def _resets_never_helped(seen: Seen) -> None:
    seen.logs[1] = ("lidar_driver", "lidar driver: reset #2 of the scan filter did not help")


def _no_monitor_restart(seen: Seen) -> None:
    seen.logs.pop(2)


def _restarts_for_ever(seen: Seen) -> None:
    seen.episodes[1] = _episode("camera", *[("restart", "unverified")] * 40, state="recovering")


def _never_gives_up(seen: Seen) -> None:
    seen.episodes[1] = _episode("camera", *[("restart", "unverified")] * 3, ("shutdown", "unverified"),
                                state="giving_up")


def _restarted_twice(seen: Seen) -> None:
    seen.episodes[1] = _episode("camera", *[("restart", "unverified")] * 2, ("shutdown", "unverified"),
                                ("log", "succeeded"), state="gave_up")


def _restart_judged_a_success(seen: Seen) -> None:  # the seed's rule: a True re-arms the chain
    seen.episodes[1] = _episode("camera", ("restart", "succeeded"), state="recovered")
    seen.episodes.append(_episode("camera", ("restart", "succeeded"), state="recovered", episode=2))


def _second_episode(seen: Seen) -> None:
    seen.episodes.append(_episode("camera", ("restart", "unverified"), state="recovering", episode=2))


def _giveup_never_ran(seen: Seen) -> None:
    seen.logs.remove(("camera", CAMERA_GIVEUP))


def _shut_down_twice(seen: Seen) -> None:
    seen.episodes[1] = _episode("camera", *[("restart", "unverified")] * 3, *[("shutdown", "unverified")] * 2,
                                ("log", "succeeded"), state="gave_up")


@pytest.mark.parametrize(("spoil", "check"), [
    (_twice, "low_battery"), (_stop_failed, "battery_critical"), (_late, "battery_critical"),
    (_never_slowed, "robot"), (_second_respawn, "lidar crash"), (_not_reactivated, "lidar crash"),
    (_resets_never_helped, "lidar scan filter"), (_no_monitor_restart, "lidar hung step"),
    (_restarts_for_ever, "camera link lost"), (_never_gives_up, "camera link lost"),
    (_restarted_twice, "camera link lost"), (_restart_judged_a_success, "camera link lost"),
    (_second_episode, "camera link lost"), (_giveup_never_ran, "camera link lost"),
    (_shut_down_twice, "camera link lost"),
], ids=lambda v: getattr(v, "__name__", v))
def test_each_misbehaviour_fails_its_check_and_only_it(spoil: Callable[[Seen], None], check: str) -> None:
    """A robot that does otherwise than the recipe says fails the check that says so, and only that one."""
    seen = Seen()
    spoil(seen)
    verdicts = _verdicts(seen)
    assert [what for what, held in verdicts.items() if not held] == [check], verdicts


def test_marks_are_firings_failures_recoveries_restarts_and_respawns() -> None:
    """The plot's marks: a failure level and its return to HEALTHY, a firing, a Monitor restart, a process exit
    and a respawn, ACTIVE again after it; a heartbeat gap is not a recovery, nor a start without a crash."""
    timeline = [
        Entry(1.0, "event", "event 'mission' fired", {"event": "mission"}),
        Entry(2.0, "status", "", {"component": "lidar_driver", "level": "ALGORITHM FAILURE"}),
        Entry(2.5, "status", "", {"component": "lidar_driver", "level": "HEALTHY"}),
        Entry(3.0, "log", "monitor: component 'lidar_driver': lifecycle restart 1 (...)", {"logger": "monitor"}),
        Entry(3.1, "log", "monitor: component 'lidar_driver': lifecycle restart 'restart lidar_driver' succeeded",
              {"logger": "monitor"}),
        Entry(4.0, "launcher", "launcher: component 'lidar_driver' exited with 3: respawn 1 of 3 in 0.50 s"),
        Entry(4.5, "launcher", "launcher: respawned 'lidar_driver' (pid 42)"),
        Entry(6.0, "status", "", {"component": "lidar_driver", "level": "HEALTHY", "silence_s": 2.0}),
        Entry(6.5, "launcher", "launcher: component 'lidar_driver' active (pid 42)"),
        Entry(7.0, "launcher", "launcher: component 'navigator' active (pid 43)"),
    ]
    assert [(t, kind) for t, kind, _ in marks(timeline)] == [
        (1.0, "firing"), (2.0, "failure"), (2.5, "recovery"), (3.0, "restart"), (4.0, "failure"), (4.5, "respawn"),
        (6.5, "recovery")]


def _recovery(t: float, text: str, component: str = "camera", **fields: Any) -> Entry:
    return Entry(t, "recovery", f"{component} recovery 1: {text}",
                 {"component": component, "source": "fallbacks", "episode": 1, **fields})


def test_an_own_recovery_is_marked_by_its_verdict_not_by_the_flaps_of_its_window() -> None:
    """From an attempt's "verifying" to its verdict, status changes are no marks, nor the HEALTHY its success set
    just before; the verdict is: recovered (a recovery), given up (a give-up). Outside a window, as before."""
    def status(t: float, level: str, component: str = "camera") -> Entry:
        return Entry(t, "status", "", {"component": component, "level": level})

    def attempt(t: float, outcome: str, component: str = "camera") -> Entry:
        return _recovery(t, outcome, component, outcome=outcome, attempt=1, action=f"{component}.restart")

    def state(t: float, name: str, component: str = "camera") -> Entry:
        return _recovery(t, name, component, state=name)

    timeline = [
        status(1.0, "COMPONENT FAILURE"), state(1.01, "recovering"),
        status(1.1, "HEALTHY"), status(1.11, "COMPONENT FAILURE"), attempt(1.12, "verifying"),
        attempt(1.13, "unverified"),
        attempt(1.3, "verifying"), status(1.31, "HEALTHY"), status(1.32, "COMPONENT FAILURE"),
        attempt(1.33, "unverified"), state(2.0, "giving_up"), state(2.1, "gave_up"),
        status(3.0, "ALGORITHM FAILURE", "lidar_driver"), state(3.01, "recovering", "lidar_driver"),
        attempt(3.05, "failed", "lidar_driver"),
        status(3.2, "HEALTHY", "lidar_driver"), attempt(3.21, "verifying", "lidar_driver"),
        attempt(4.2, "verified", "lidar_driver"), state(4.2, "recovered", "lidar_driver"),
        status(5.0, "COMPONENT FAILURE", "lidar_driver"), state(5.01, "recovering", "lidar_driver"),
        status(6.0, "HEALTHY", "lidar_driver"), state(6.0, "cancelled", "lidar_driver"),
    ]
    assert [(t, kind) for t, kind, _ in marks(timeline)] == [
        (1.0, "failure"), (2.1, "giveup"), (3.0, "failure"), (4.2, "recovery"), (5.0, "failure"), (6.0, "recovery")]


def test_the_camera_check_says_how_far_the_chain_got() -> None:
    """The camera check's text counts the attempts in runs and says when the episode is still open (a chain that
    restarts for ever is seen as such, not as a missing record)."""
    seen = Seen()
    [held] = [c.observe() for c in checks(seen, multiprocessing=True) if c.what == "camera link lost"]  # type: ignore[arg-type]
    assert held == (True, "1 episode: restart x3 unverified -> shutdown unverified -> log succeeded; gave up; "
                          "give-up line logged: True")
    _restarts_for_ever(seen)
    [held] = [c.observe() for c in checks(seen, multiprocessing=True) if c.what == "camera link lost"]  # type: ignore[arg-type]
    assert held == (False, "1 episode: restart x40 unverified; still recovering; give-up line logged: True")


def test_output_dir_is_made_and_a_file_in_the_way_is_refused(tmp_path: Path) -> None:
    """--output: a new path is made; a file at it (or above it) is an InvalidOutput naming it, nothing made."""
    assert output_dir(str(tmp_path / "a" / "b")).is_dir()
    (tmp_path / "f").write_text("x")
    for path in (tmp_path / "f", tmp_path / "f" / "sub"):
        with pytest.raises(InvalidOutput, match=r"'.*/f' is a file; expected a directory"):
            output_dir(str(path))
    assert (tmp_path / "f").read_text() == "x"
