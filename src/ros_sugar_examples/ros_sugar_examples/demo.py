"""`make demo`: the flagship recipe on the real Launcher, one process per component; exits 0 when the
robot behaved as written.

The recipe is `recipe()`: a lidar driver whose scan filter fails (its fallbacks reset it three
times, backing off, then restart it), a battery draining on ``/battery_level``, a navigator, and
one event, ``low_battery``, whose actions log and stop the navigator. The Launcher runs the
Monitor and each component in a process of its own (their log lines echoed as ``[name] ...``).

`main()` is the demo around it: it brings the recipe up with ``launcher.start()`` (the first half
of ``launcher.bringup()``), watches it from outside through a `Probe` (status topics, the Monitor's
``/sugar/events`` traces, ``/rosout``, ``get_state``), shuts it down with ``launcher.stop()``, prints
the timeline and checks it against the recipe. Exit code 0 when every expectation held, 1 naming
each that did not; SIGINT or SIGTERM (128 + the signal) shuts the Launcher down first.
"""

from __future__ import annotations

import io
import logging
import signal
import sys
import time
from types import FrameType
from typing import TextIO

from std_msgs.msg import Float32 as RosFloat32

from ros_sugar import actions
from ros_sugar.core import Action, Backoff, BaseComponentConfig, ComponentFallbacks, Event, Fallback
from ros_sugar.io import Topic
from ros_sugar.io.supported_types import Float32
from ros_sugar_monitor import Launcher

from .components import GO_TOPIC, BatterySimulator, LidarDriver, Navigator
from .probe import Probe

COMPONENTS = ("lidar_driver", "battery", "navigator")
DEADLINE = 20.0  # seconds, from start, for everything the recipe says to have happened


def recipe() -> Launcher:
    """The flagship recipe, as a user writes it."""
    config = BaseComponentConfig(loop_rate=20, status_rate=4, fallback_backoff=Backoff(initial=0.2, max_delay=1.0))
    battery_level = Topic(name="/battery_level", msg_type=Float32)
    go = Topic(name=GO_TOPIC, msg_type="std_msgs/msg/Empty", data_timeout=None)  # the demo starts the scenario
    battery = BatterySimulator("battery", config=BaseComponentConfig(loop_rate=5), inputs=[go],
                               outputs=[battery_level])
    navigator = Navigator("navigator", config=config)
    lidar = LidarDriver("lidar_driver", config=config, inputs=[go])
    lidar.fallbacks = ComponentFallbacks(on_algorithm_fail=Fallback(
        [Action(lidar.reset_algorithm), Action(lidar.restart)], max_retries=3))

    low_battery = Event(battery_level.msg.data < 10.0, on_change=True, name="low_battery")
    launcher = Launcher()
    launcher.add_pkg(components=[lidar, battery, navigator], multiprocessing=True,
                     events_actions={low_battery: [actions.log(msg="battery low: stopping the navigator"),
                                                   actions.stop(component=navigator)]})
    launcher.on_process_fail(max_retries=3)
    return launcher


# --- the demo around the recipe: watch it, then check it ---------------------------------------------
def _resets(probe: Probe) -> int:
    return sum(1 for name, line in probe.logs if name == "lidar_driver" and "reset #" in line)


def _lidar_recovered(probe: Probe) -> bool:
    return probe.levels["lidar_driver"][-2:] == ["ALGORITHM FAILURE", "HEALTHY"]


def _navigator_stopped(probe: Probe) -> bool:
    return any(f.event == "low_battery" and any(a[0].startswith("stop") for a in f.actions) for f in probe.firings)


def _battery_drained(probe: Probe) -> bool:
    return BatterySimulator.FLOOR in probe.data["/battery_level"]


def _watch(launcher: Launcher, probe: Probe) -> list[str]:
    """Start the system, wait for what the recipe says will happen; the problems seen (none: [])."""
    launcher.start()
    pids = ", ".join(f"{name} (pid {p.pid})" for name in ("monitor", *COMPONENTS) if (p := launcher.process(name)))
    print(f"demo: up in {time.monotonic() - probe.t0:.1f} s: {pids}")
    probe.note("launcher.start() returned: every component ACTIVE")
    problem = probe.go(GO_TOPIC, DEADLINE / 2)
    if problem is not None:
        return [problem]
    deadline = probe.t0 + DEADLINE
    problems = [p for p in (
        probe.until(lambda: _lidar_recovered(probe), deadline - time.monotonic(),
                    "lidar_driver status HEALTHY -> ALGORITHM FAILURE -> HEALTHY"),
        probe.until(lambda: _navigator_stopped(probe), deadline - time.monotonic(),
                    "event 'low_battery' firing and its stop action"),
        # once the battery sits at its floor, every level below 10 has been published: a second
        # low_battery firing would have come by the time the navigator answers get_state
        probe.until(lambda: _battery_drained(probe), deadline - time.monotonic(),
                    f"the battery drained to {BatterySimulator.FLOOR}"),
    ) if p is not None]
    state = probe.lifecycle_state("navigator")
    probe.note(f"navigator lifecycle state: {state}")
    if state != "inactive":
        problems.append(f"the navigator is {state}, not inactive")
    return problems


def _check(probe: Probe, launcher: Launcher) -> list[str]:
    """What the recipe says, against what the probe saw."""
    problems: list[str] = []
    levels = " -> ".join(probe.levels["lidar_driver"])
    if levels != "HEALTHY -> ALGORITHM FAILURE -> HEALTHY":
        problems.append(f"lidar_driver status went {levels or 'unheard'}, not HEALTHY -> ALGORITHM FAILURE -> HEALTHY")
    if _resets(probe) != 3:
        problems.append(f"lidar_driver was reset {_resets(probe)} times, not 3 (max_retries=3) before its restart")
    firings = [f for f in probe.firings if f.event == "low_battery"]
    if len(firings) != 1:
        problems.append(f"low_battery fired {len(firings)} times, not once")
    for firing in firings:
        if firing.values.get("/battery_level.data") != 9.5:
            problems.append(f"low_battery fired on {firing.values}, not at the first level below 10 (9.5)")
        names = [a[0].split("(")[0] for a in firing.actions]
        failed = [a[0] for a in firing.actions if not a[1]]
        if names != ["log", "stop"] or failed:
            problems.append(f"low_battery ran {names} ({'failed: ' + ', '.join(failed) if failed else 'ok'}), "
                            "not log then stop")
    for name in ("monitor", *COMPONENTS):
        proc = launcher.process(name)
        code = proc.poll() if proc is not None else None
        if code != 0:
            problems.append(f"process {name} ended with {code}, not 0")
    return problems


def _print_timeline(probe: Probe, out: TextIO) -> None:
    print("\ndemo: timeline (seconds since start)", file=out)
    for t, text in probe.timeline:
        print(f"  {t:6.2f}  {text}", file=out)


class _Interrupted(SystemExit):
    pass


def _interrupt(signum: int, _frame: FrameType | None) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)  # one is enough: the shutdown below has deadlines of its own
    print(f"demo: {signal.Signals(signum).name}: shutting the system down", flush=True)
    raise _Interrupted(128 + signum)


def main() -> int:
    if isinstance(sys.stdout, io.TextIOWrapper):
        sys.stdout.reconfigure(line_buffering=True)  # the children's echoed lines and ours, in order
    logging.basicConfig(level=logging.INFO, format="[launcher] %(message)s", stream=sys.stdout)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    probe = Probe("demo_probe")
    launcher = recipe()
    try:
        probe.watch_status("lidar_driver")
        probe.watch_data("/battery_level", RosFloat32)
        probe.watch_log("lidar_driver", "reset #", "fallback 'lidar_driver.restart'")
        print("demo: bringing up the recipe: monitor, " + ", ".join(COMPONENTS) + " (one process each)")
        problems = _watch(launcher, probe)
        launcher.stop()
        probe.note("launcher stopped")
        problems += _check(probe, launcher)
    finally:
        launcher.stop()  # nothing to do if already stopped; the clean-up on an interrupt or an error
        probe.close()
    _print_timeline(probe, sys.stdout)
    took = probe.timeline[-1][0] if probe.timeline else 0.0
    if problems:
        print(f"\ndemo: the robot did NOT behave as the recipe says ({took:.1f} s):", *problems, sep="\n  - ")
        return 1
    print(f"\ndemo: the robot behaved as the recipe says ({took:.1f} s); every process exited with 0")
    return 0


if __name__ == "__main__":
    sys.exit(main())
