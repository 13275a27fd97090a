"""(e) Recovery time: kill -9 of a component -> ACTIVE again; a hung step -> restarted (ACTIVE again in
a new process). The floor: a raw rclpy process started and answering a get_state (`bringup.raw_bringup`
with one node), the least a recovery that starts a process can take.

A multi-process Launcher with one `Sink` component ("victim"); ``on_process_fail`` with a constant
0.2 s back-off; the Monitor's `RestartPolicy` and the component's config as the hung-step test's:
step_timeout 0.3 s, failure_timeout 0.3 s, lifecycle_deadline 1 s (the lifecycle restart, which
cannot unstick a hung step, gets that long), then a respawn after a 0.2 s back-off.
The hung step is measured first: a restart still within its deadline (one of the Monitor's after a
kill -9, see below) holds back the next one (`HealthWatch`). The time of "ACTIVE again" is when the
Launcher logs ``component 'victim' active`` for the new process (the end of its configure +
activate); get_state from outside confirms it.
After a kill -9 the Monitor, too, sees the heartbeat stop (heartbeat_timeout 1 s, the default) and
asks for a lifecycle restart, then a respawn, while the Launcher respawns the process: the figure is
what a recipe with these settings gets.
Targets (the issue's "< 2 s plus the configured back-off"): kill -9: 2 s + 0.2 s;
hung step: 2 s + what is configured before a respawn is asked (step_timeout + failure_timeout +
lifecycle_deadline + back-off).
"""

from __future__ import annotations

import logging
import re
import signal
import statistics
import threading
import time

from _common import WAIT, Figure, Observer, children_logged, figure

SECTION = "e recovery"
KILLS = 3
BACKOFF = 0.2
STEP_TIMEOUT, FAILURE_TIMEOUT, LIFECYCLE_DEADLINE = 0.3, 0.3, 1.0
_ACTIVE = re.compile(r"component 'victim' active \(pid (\d+)\)")


class _ActiveLog(logging.Handler):
    """Keeps (pid, monotonic time) of each "component 'victim' active" line of the Launcher."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.active: list[tuple[int, float]] = []
        self._lock2 = threading.Lock()

    def emit(self, record: logging.LogRecord) -> None:
        now = time.monotonic()
        match = _ACTIVE.search(record.getMessage())
        if match:
            with self._lock2:
                self.active.append((int(match.group(1)), now))

    def after(self, pid: int) -> float | None:
        with self._lock2:
            return next((t for p, t in self.active if p != pid), None) if self.active else None


def run() -> list[Figure]:
    from _recipe import Sink
    from bringup import raw_bringup

    from ros_sugar.core.config import Backoff, BaseComponentConfig
    from ros_sugar.testing import wait_for
    from ros_sugar_monitor import Launcher
    from ros_sugar_monitor.health import RestartPolicy
    from ros_sugar_monitor.processes import ProcessSupervisor

    fixed = Backoff(initial=BACKOFF, factor=1.0, max_delay=BACKOFF)
    config = BaseComponentConfig(step_timeout=STEP_TIMEOUT, heartbeat_timeout=1.0)
    policy = RestartPolicy(start_grace=10.0, failure_timeout=FAILURE_TIMEOUT, lifecycle_deadline=LIFECYCLE_DEADLINE,
                           respawn_deadline=15.0, max_retries=5, backoff=fixed, stable_after=5.0)
    launcher = Launcher(activation_timeout=WAIT, health_policy=policy)
    launcher.add_pkg(components=[Sink("victim", config=config)], multiprocessing=True)
    launcher.on_process_fail(max_retries=KILLS + 2, backoff=fixed)
    log = _ActiveLog()
    launcher_log = logging.getLogger("ros_sugar_monitor.launcher")
    launcher_log.addHandler(log)
    saved_level = launcher_log.level
    launcher_log.setLevel(logging.INFO)
    kills: list[float] = []
    hung = 0.0
    try:
        with Observer("bench_recovery") as obs, ProcessSupervisor() as supervisor, children_logged("recovery"):
            raw_s = min(raw_bringup(supervisor, obs, [f"raw_recovery_{i}"])[0] for i in range(3))
            launcher.start()
            try:
                old = launcher.process("victim")
                assert old is not None
                assert obs.call("victim", "hang_next_step") is True
                hung_at = time.monotonic()
                at = wait_for(lambda: log.after(old.pid), WAIT, what="the hung victim respawned and ACTIVE")
                hung = at - hung_at
                wait_for(lambda: obs.state("victim") == "active", WAIT, what="the respawned victim ACTIVE (get_state)")
                log.active.clear()
                for _ in range(KILLS):
                    old = launcher.process("victim")
                    assert old is not None
                    wait_for(lambda: obs.state("victim") == "active", WAIT, what="the victim ACTIVE")
                    killed = time.monotonic()
                    old.send_signal(signal.SIGKILL)
                    at = wait_for(lambda old=old: log.after(old.pid), WAIT, what="the victim ACTIVE again")
                    kills.append(at - killed)
                    wait_for(lambda: obs.state("victim") == "active", WAIT, what="the victim ACTIVE (get_state)")
                    log.active.clear()
            finally:
                launcher.stop()
    finally:
        launcher_log.removeHandler(log)
        launcher_log.setLevel(saved_level)
    allowance = STEP_TIMEOUT + FAILURE_TIMEOUT + LIFECYCLE_DEADLINE + BACKOFF
    print(f"  kill -9 -> ACTIVE: {', '.join(f'{k:.2f}' for k in kills)} s; hung step -> ACTIVE: {hung:.2f} s; "
          f"raw process up: {raw_s:.2f} s")
    return [
        figure(SECTION, f"kill -9 -> ACTIVE again (median of {KILLS}; back-off {BACKOFF:g} s) vs a raw process up",
               statistics.median(kills), raw_s, "s", value_below=2.0 + BACKOFF),
        figure(SECTION, f"hung step -> restarted, ACTIVE in a new process (configured waits {allowance:g} s)",
               hung, raw_s, "s", value_below=2.0 + allowance),
    ]
