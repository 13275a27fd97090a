"""The demo around the flagship recipe: bring it up, start the scenario, watch it, check it, report it.

`run(launcher, argv)` brings the recipe up with ``launcher.start()`` (the first half of
``launcher.bringup()``), starts the scenario with a goal on ``/demo/go`` once everything watching
has found everything it watches, waits (with a deadline) until every `Check` holds, shuts the
system down with ``launcher.stop()``, checks again (every process exited with 0, each event fired
exactly once), prints the timeline and a summary table, and writes ``<output>/<name>.json`` and
``<output>/<name>.png`` (ros_sugar_examples.report). It watches from outside, as any ROS 2 tool
could (`Probe`), and through the Launcher's own log lines (it runs in this process).

Exit code 0 when every check held, 1 naming each that did not; SIGINT or SIGTERM shuts the
Launcher down first and exits with 128 + the signal.
"""

from __future__ import annotations

import argparse
import io
import logging
import math
import signal
import sys
import time
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any

import attrs
from geometry_msgs.msg import Point, Twist
from nav_msgs.msg import Odometry as OdometryMsg
from std_msgs.msg import Float32

from ros_sugar_monitor import Launcher

from .components import CRASH_EXIT_CODE, BatterySimulator, Navigator
from .probe import Episode, Firing, Probe
from .report import InvalidOutput, output_dir, write_json, write_plot
from .scenario import CAMERA_GIVEUP, CAMERA_RESTARTS, ZONE

GOAL = (10.0, 0.0)  # the mission: a goal the battery does not let the robot reach
LOW, CRITICAL = 15.0, 10.0  # the recipe's battery thresholds
DEADLINE = 40.0  # seconds from the start for everything the recipe says to have happened
LIDAR = "lidar_driver"
CAMERA = "camera"
# the camera's one recovery episode, as the recipe says: (action, outcome) of each attempt, in order
CAMERA_ESCALATION = ([("restart", "unverified")] * CAMERA_RESTARTS + [("shutdown", "unverified")]
                     + [("log", "succeeded")])


@attrs.frozen
class Check:
    """What the recipe says (`what`, `expected`) and how to see it: `observe()` -> (held, what was seen)."""

    what: str
    expected: str
    observe: Callable[[], tuple[bool, str]]


def _first_below(threshold: float) -> float:
    """The first battery level the simulator publishes below `threshold`."""
    level = BatterySimulator.START
    while level >= threshold:
        level -= BatterySimulator.DRAIN
    return level


def _fired(probe: Probe, event: str) -> list[Firing]:
    return [f for f in probe.firings if f.event == event]


def _firing_check(probe: Probe, event: str, actions: Sequence[str], value: tuple[str, Callable[[float], bool], str]
                  ) -> tuple[bool, str]:
    """`event` fired once, on a value `value[1]` accepts, and its actions (in order) all succeeded."""
    firings = _fired(probe, event)
    if len(firings) != 1:
        return False, f"fired {len(firings)} times"
    firing = firings[0]
    key, accept, _ = value
    seen = firing.values.get(key)
    names = [a[0] for a in firing.actions]
    failed = [a[0] for a in firing.actions if not a[1]]
    latency = ", ".join(f"{a[0]} {a[3] * 1e3:.1f} ms" for a in firing.actions)
    shown = f"{seen:.2f}" if isinstance(seen, float) else seen
    text = f"once, {key} = {shown}; {latency or 'no action yet'}"
    ok = isinstance(seen, (int, float)) and accept(float(seen)) and names == list(actions) and not failed
    return ok, text + (f"; FAILED: {', '.join(failed)}" if failed else "")


def _lines(probe: Probe, logger: str, mark: str) -> list[str]:
    return [line for name, line in probe.logs if name == logger and mark in line]


def _speeds(probe: Probe) -> list[float]:
    """The navigator's commanded speeds along x, repeats collapsed."""
    speeds: list[float] = []
    for _, v in probe.series["/cmd_vel"]:
        v = round(v, 2)
        if not speeds or speeds[-1] != v:
            speeds.append(v)
    return speeds


def _own_episodes(probe: Probe, component: str) -> list[Episode]:
    """`component`'s recovery episodes by its own fallbacks, in the order they started."""
    return [e for e in probe.episodes if e.component == component and e.source == "fallbacks"]


def _attempts(episode: Episode) -> list[tuple[str, str]]:
    """(action, outcome) of each attempt of `episode`; a component method by its name only."""
    return [(action.rsplit(".", 1)[-1], outcome) for action, outcome, _, _ in episode.attempts]


def _runs(attempts: list[tuple[str, str]]) -> str:
    """``restart x3 unverified -> shutdown unverified -> log succeeded``: repeats counted."""
    runs: list[list[Any]] = []
    for attempt in attempts:
        if runs and runs[-1][0] == attempt:
            runs[-1][1] += 1
        else:
            runs.append([attempt, 1])
    return " -> ".join(f"{a}{f' x{n}' if n > 1 else ''} {o}" for (a, o), n in runs) or "no attempt"


def checks(probe: Probe, *, multiprocessing: bool) -> list[Check]:
    """Everything the recipe says the robot does, as seen from outside."""
    low, critical = _first_below(LOW), _first_below(CRITICAL)

    def lidar_levels() -> list[str]:
        return probe.levels.get(LIDAR, [])

    def robot() -> tuple[bool, str]:
        speeds = _speeds(probe)
        moving = [s for s in speeds if s != 0.0]
        ok = moving == [Navigator.CRUISE, Navigator.SLOW] and speeds[-1:] == [0.0]
        return ok, " -> ".join(f"{s:g}" for s in speeds) + " m/s"

    def algorithm() -> tuple[bool, str]:
        resets = _lines(probe, LIDAR, "reset #")
        ok = (lidar_levels()[:3] == ["HEALTHY", "ALGORITHM FAILURE", "HEALTHY"]
              and [r.split(" of ")[0] for r in resets] == ["lidar driver: reset #1", "lidar driver: reset #2"]
              and "did not help" in resets[0] and "cleared the fault" in resets[1])
        return ok, f"{' -> '.join(lidar_levels()[:3])}; {len(resets)} resets"

    def restarts() -> list[str]:
        return _lines(probe, "monitor", f"component '{LIDAR}': lifecycle restart 'restart {LIDAR}' succeeded")

    def hung() -> tuple[bool, str]:
        hung_reported = any("step hung" in e.text for e in probe.timeline if e.kind == "status")
        ok = hung_reported and lidar_levels()[3:5] == ["COMPONENT FAILURE", "HEALTHY"] and len(restarts()) >= 1
        return ok, (f"step hung reported: {hung_reported}; Monitor lifecycle restarts: {len(restarts())}; "
                    f"then {' -> '.join(lidar_levels()[3:5]) or 'nothing'}")

    def respawned() -> tuple[bool, str]:
        exited = _lines(probe, "launcher", f"component '{LIDAR}' exited with {CRASH_EXIT_CODE}")
        respawns = _lines(probe, "launcher", f"respawned '{LIDAR}'")
        pid = respawns[-1].rsplit("pid ", 1)[-1].rstrip(")") if respawns else "?"
        active = _lines(probe, "launcher", f"component '{LIDAR}' active (pid {pid})")
        heard_again = any(e.fields.get("component") == LIDAR and "silence_s" in e.fields for e in probe.timeline)
        ok = len(exited) == 1 and len(respawns) == 1 and len(active) == 1 and heard_again
        return ok, (f"exits with {CRASH_EXIT_CODE}: {len(exited)}, respawns: {len(respawns)}, ACTIVE again: "
                    f"{len(active)} (pid {pid}), heartbeat back: {heard_again}")

    def restarted_after_crash() -> tuple[bool, str]:
        ok = lidar_levels()[5:7] == ["COMPONENT FAILURE", "HEALTHY"] and len(restarts()) >= 2
        return ok, f"{' -> '.join(lidar_levels()[5:7]) or 'nothing'}; Monitor lifecycle restarts: {len(restarts())}"

    def camera() -> tuple[bool, str]:
        episodes = _own_episodes(probe, CAMERA)
        if not episodes:
            return False, "no recovery episode"
        episode = episodes[0]
        attempts = _attempts(episode)
        gave_up_logged = bool(_lines(probe, CAMERA, CAMERA_GIVEUP))
        ok = (len(episodes) == 1 and episode.closed and episode.state == "gave_up" and attempts == CAMERA_ESCALATION
              and gave_up_logged)
        state = episode.state.replace("_", " ") if episode.closed else f"still {episode.state.replace('_', ' ')}"
        return ok, (f"{len(episodes)} episode{'s' if len(episodes) > 1 else ''}: {_runs(attempts)}; {state}; "
                    f"give-up line logged: {gave_up_logged}")

    crash = (Check("lidar crash", "its process exits; respawned and ACTIVE again (launcher.on_process_fail)",
                   respawned) if multiprocessing else
             Check("lidar crash", "one process: no respawn; DeviceLost -> lifecycle restart by the Monitor",
                   restarted_after_crash))
    return [
        Check("mission", "fires once; navigator.navigate_to(x=10, y=0)",
              lambda: _firing_check(probe, "mission", ["navigator.navigate_to"],
                                    ("/demo/go.x", lambda v: v == GOAL[0], ""))),
        Check("zone_entered", f"fires once (on_change) at {ZONE[0]:g} <= x <= {ZONE[1]:g}; log",
              lambda: _firing_check(probe, "zone_entered", ["log"],
                                    ("/odom.pose.pose.position.x", lambda v: ZONE[0] <= v <= ZONE[1], ""))),
        Check("low_battery", f"fires once at {low:g} (< {LOW:g}); navigator.slow_down",
              lambda: _firing_check(probe, "low_battery", ["navigator.slow_down"],
                                    ("/battery_level.data", lambda v: math.isclose(v, low), ""))),
        Check("battery_critical", f"fires once at {critical:g} (< {CRITICAL:g}); log, navigator.stop",
              lambda: _firing_check(probe, "battery_critical", ["log", "navigator.stop"],
                                    ("/battery_level.data", lambda v: math.isclose(v, critical), ""))),
        Check("robot", f"cruises at {Navigator.CRUISE:g}, slows to {Navigator.SLOW:g}, stops", robot),
        Check("lidar scan filter", "ALGORITHM FAILURE; reset #1 fails, reset #2 clears it; HEALTHY", algorithm),
        Check("lidar hung step", "reported (step_timeout); lifecycle restart by the Monitor; HEALTHY", hung),
        crash,
        Check("camera link lost", f"a restart does not fix it: restart x{CAMERA_RESTARTS} (each unverified), "
                                  "shutdown once, give-up (log), one episode", camera),
    ]


_FINAL_STATES = {"navigator": ("active", "active (a robot stop is not a lifecycle stop)"),
                 CAMERA: ("finalized", "finalized (its own fallbacks shut it down)")}


def _state_check(name: str, state: str) -> Check:
    wanted, expected = _FINAL_STATES.get(name, ("active", "active"))
    return Check(f"{name} lifecycle", expected, lambda: (state == wanted, state))


def _final_checks(launcher: Launcher, states: dict[str, str]) -> list[Check]:
    """After the shutdown: lifecycle states seen just before it, and (multi-process) every exit code."""
    result = [_state_check(name, state) for name, state in states.items()]
    if launcher.multiprocessing:
        def codes() -> tuple[bool, str]:
            seen = {}
            for name in ("monitor", *(c.component_name for c in launcher.components)):
                proc = launcher.process(name)
                seen[name] = proc.poll() if proc is not None else None
            return all(code == 0 for code in seen.values()), ", ".join(f"{k} {v}" for k, v in seen.items())

        result.append(Check("shutdown", "every process exits with 0", codes))
    return result


class _LauncherLog(logging.Handler):
    """The Launcher's log lines (it logs in this process) handed to the probe as logger ``launcher``."""

    def __init__(self, probe: Probe) -> None:
        super().__init__()
        self.probe = probe

    def emit(self, record: logging.LogRecord) -> None:
        self.probe.log_line("launcher", record.getMessage(), kind="launcher")


def _watch(launcher: Launcher, probe: Probe, wanted: list[Check]) -> list[str]:
    """Start the system and the scenario; wait until every check holds. The problems seen ([] when none)."""
    launcher.start()
    if launcher.multiprocessing:
        pids = ", ".join(f"{name} (pid {p.pid})" for name in ("monitor", *(c.component_name for c in
                                                                           launcher.components))
                         if (p := launcher.process(name)))
        print(f"demo: up in {probe.now():.1f} s: {pids}")
    else:
        print(f"demo: up in {probe.now():.1f} s: every component and the Monitor in this process")
    probe.note("launcher.start() returned: every component ACTIVE")
    problem = probe.go("/demo/go", Point(x=GOAL[0], y=GOAL[1]), DEADLINE / 2, starters=3)  # lidar, camera, Monitor
    if problem is not None:
        return [problem]
    pending = probe.until(lambda: all(c.observe()[0] for c in wanted), DEADLINE - probe.now(),
                          "everything the recipe says")
    return [] if pending is None else [f"{pending} (see the table)"]


def _print_timeline(probe: Probe) -> None:
    print("\ndemo: timeline (seconds since the demo started)")
    for e in probe.timeline:
        print(f"  {e.t:6.2f}  {e.kind:<8}  {e.text}")


def _print_table(rows: list[tuple[Check, bool, str]]) -> None:
    widths = [max(len(r[0].what) for r in rows), max(len(r[0].expected) for r in rows)]
    print("\ndemo: summary")
    print(f"  {'':4}  {'what':<{widths[0]}}  {'the recipe says':<{widths[1]}}  seen")
    for check, ok, seen in rows:
        print(f"  {'ok' if ok else 'FAIL':4}  {check.what:<{widths[0]}}  {check.expected:<{widths[1]}}  {seen}")


def _counts(probe: Probe) -> str:
    latencies = sorted(a[3] for f in probe.firings for a in f.actions)
    median = f", median trigger-to-action {latencies[len(latencies) // 2] * 1e3:.1f} ms" if latencies else ""
    kinds = [e.kind for e in probe.timeline]
    return (f"{len(probe.firings)} firings, {len(latencies)} actions{median}; "
            f"{sum(1 for e in probe.timeline if e.kind == 'status' and e.fields.get('level') not in (None, 'HEALTHY'))}"
            f" failures reported; {len(probe.episodes)} recovery episodes "
            f"({sum(1 for e in probe.episodes if e.state == 'gave_up')} given up); "
            f"{kinds.count('launcher')} launcher lines")


class _Interrupted(SystemExit):
    pass


def _interrupt(signum: int, _frame: FrameType | None) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)  # one is enough: the shutdown below has deadlines of its own
    print(f"demo: {signal.Signals(signum).name}: shutting the system down", flush=True)
    raise _Interrupted(128 + signum)


def web_command(namespace: str = "") -> str:
    """The ``sugar web`` command that watches this run (docs/web.md), from another shell of this workspace."""
    import os

    domain = os.environ.get("ROS_DOMAIN_ID")
    return ((f"ROS_DOMAIN_ID={domain} " if domain else "") + "scripts/env.sh sugar web"
            + (f" --namespace {namespace}" if namespace.strip("/") else ""))


def run(launcher: Launcher, argv: Sequence[str] = ()) -> int:
    """Run the flagship recipe's `launcher` as the demo; the exit code (module doc)."""
    mode = "multi-process" if launcher.multiprocessing else "threaded"
    parser = argparse.ArgumentParser(description=f"the flagship recipe, {mode}, watched and checked")
    parser.add_argument("--output", default="demo-output", help="directory for the JSON timeline and the plot")
    args = parser.parse_args(list(argv))
    try:
        out = output_dir(args.output)
    except InvalidOutput as exc:
        parser.error(str(exc))  # exit 2, before anything starts
    name = "flagship" if launcher.multiprocessing else "threaded"
    if isinstance(sys.stdout, io.TextIOWrapper):
        sys.stdout.reconfigure(line_buffering=True)  # the children's echoed lines and ours, in order
    logging.basicConfig(level=logging.INFO, format="[launcher] %(message)s", stream=sys.stdout)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _interrupt)
    probe = Probe("demo_probe")
    handler = _LauncherLog(probe)
    logging.getLogger("ros_sugar_monitor.launcher").addHandler(handler)
    components = [c.component_name for c in launcher.components]
    for component in components:
        probe.watch_status(component)
    probe.watch_data("/battery_level", Float32)
    probe.watch_data("/odom", OdometryMsg, "pose.pose.position.x")
    probe.watch_data("/cmd_vel", Twist, "linear.x")
    probe.watch_log(LIDAR, "reset #", "device", "running fallback 'lidar_driver.re")
    probe.watch_log("monitor", "lifecycle restart", "respawn", "a new process")
    probe.watch_log(CAMERA, "camera driver:", CAMERA_GIVEUP)
    probe.watch_log("navigator", "navigator:")
    probe.watch_log("launcher", "exited with", "respawn", "' active (pid")
    wanted = checks(probe, multiprocessing=launcher.multiprocessing)
    print(f"demo: watch it in a browser: {web_command(launcher.recipe.namespace)}, then open http://127.0.0.1:8321/")
    print(f"demo: bringing up the flagship recipe ({mode}): monitor, {', '.join(components)}"
          + (" (one process each)" if launcher.multiprocessing else " (one process, a thread each)"))
    if not launcher.multiprocessing:
        print("demo: threaded mode: a crashed thread cannot be respawned; the lidar's crash is an exception in "
              "its step, and the Monitor's lifecycle restart is the recovery")
    started = time.time()
    states: dict[str, str] = {}
    try:
        problems = _watch(launcher, probe, wanted)
        states = {n: probe.lifecycle_state(n) for n in ("navigator", LIDAR, CAMERA)}
        probe.note("lifecycle states (get_state): " + ", ".join(f"{n} {s}" for n, s in states.items()))
        launcher.stop()
        probe.note("launcher stopped")
    finally:
        launcher.stop()  # nothing to do if already stopped; the clean-up on an interrupt or an error
        logging.getLogger("ros_sugar_monitor.launcher").removeHandler(handler)
        probe.close()
    rows = [(c, *c.observe()) for c in wanted + _final_checks(launcher, states)]
    _print_timeline(probe)
    _print_table(rows)
    print(f"\ndemo: {_counts(probe)}")
    ok = not problems and all(r[1] for r in rows)
    json_path = write_json(out / f"{name}.json", probe, rows, mode=mode, started=started, ok=ok)
    png_path = write_plot(out / f"{name}.png", probe, title=f"Sugar flagship recipe ({mode})", zone=ZONE,
                          thresholds=(LOW, CRITICAL))
    print(f"demo: timeline written to {json_path}, plot to {png_path}")
    took = probe.timeline[-1].t if probe.timeline else 0.0
    if not ok:
        failed = [f"{c.what}: expected {c.expected}; seen {seen}" for c, held, seen in rows if not held]
        print(f"\ndemo: the robot did NOT behave as the recipe says ({took:.1f} s):", *problems, *failed,
              sep="\n  - ")
        return 1
    print(f"\ndemo: the robot behaved as the recipe says ({took:.1f} s)")
    return 0
