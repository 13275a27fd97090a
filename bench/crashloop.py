"""(e) CPU during a crash loop: the whole system (the Launcher, the Monitor, a healthy component and every
process of the crashing one, reaped ones included: `system_cpu_seconds`) over WINDOW seconds while one
component exits in its configure on every start, with the default back-off (``on_process_fail`` defaults:
0.5 s doubling to 10 s) and no budget (``max_retries=None``), so the loop lasts the whole window.
Baseline: the same recipe with a healthy component in its place, over the same window.
Also printed: the respawns in the window and their spacing (the back-off growing).
Target: the loop costs less than one core of the machine (it must not starve the healthy part).
"""

from __future__ import annotations

import itertools
import logging
import threading
import time

from _common import WAIT, Figure, children_logged, figure, system_cpu_seconds

SECTION = "e recovery"
WINDOW = 15.0  # seconds measured after start() returns


class _Respawns(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.at: list[float] = []
        self._guard = threading.Lock()

    def emit(self, record: logging.LogRecord) -> None:
        if "respawned 'crasher'" in record.getMessage():
            with self._guard:
                self.at.append(time.monotonic())


def _cpu(crash: bool) -> tuple[float, list[float]]:
    """Cores used (CPU s / wall s) over WINDOW, and the respawn times."""
    from _recipe import Crasher, Sink

    from ros_sugar_monitor import Launcher

    launcher = Launcher(activation_timeout=WAIT)
    launcher.add_pkg(components=[Crasher("crasher") if crash else Sink("crasher"), Sink("bystander")],
                     multiprocessing=True)
    launcher.on_process_fail(max_retries=None)
    log = _Respawns()
    launcher_log = logging.getLogger("ros_sugar_monitor.launcher")
    saved = launcher_log.level
    launcher_log.addHandler(log)
    launcher_log.setLevel(logging.INFO)
    try:
        with children_logged("crashloop"):
            launcher.start()
            try:
                cpu0, t0 = system_cpu_seconds(), time.monotonic()
                launcher.wait(WINDOW)  # the window: nothing asks for a shutdown, so this is a bounded wait
                cpu1, t1 = system_cpu_seconds(), time.monotonic()
                assert (p := launcher.process("bystander")) is not None and p.poll() is None, "bystander died"
            finally:
                launcher.stop()
    finally:
        launcher_log.removeHandler(log)
        launcher_log.setLevel(saved)
    return (cpu1 - cpu0) / (t1 - t0), log.at


def run() -> list[Figure]:
    healthy, _ = _cpu(crash=False)
    looping, respawns = _cpu(crash=True)
    gaps = [b - a for a, b in itertools.pairwise(respawns)]
    print(f"  crash loop: {looping:.3f} cores over {WINDOW:g} s, {len(respawns)} respawn(s), spacing "
          f"{', '.join(f'{g:.2f}' for g in gaps)} s; healthy recipe: {healthy:.3f} cores")
    return [figure(SECTION, f"CPU during a crash loop ({WINDOW:g} s, {len(respawns)} respawns, default back-off) "
                            "vs the same recipe healthy", looping, healthy, "core", value_below=1.0)]
