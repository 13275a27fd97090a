"""(d) Bring-up time and resident memory of 1, 5 and 20 components in multi-process mode.

Sugar: ``_bringup_recipe.py N`` in a process of its own (the Launcher, then the Monitor and one
`component` process per component); the time is the Launcher's own ``N component(s) up in T s``
(`Launcher.start()`: processes started, each component configured and activated over
lifecycle_msgs); the memory is the RSS of that process and all its descendants, once up.
The floor: N plain rclpy processes (`_raw_node.py`, a node with two services) started at once by
the bench, up when each has answered a get_state through the Launcher's own readiness check
(`LifecycleClient.wait_ready`); their RSS summed.
"""

from __future__ import annotations

import re
import signal
import sys
import threading
import time
from typing import Any

from _common import BENCH_DIR, WAIT, Figure, Observer, cmdline, descendants, figure, pss_kib, rss_kib, tree_rss_mib

SECTION = "d bringup"
SIZES = (1, 5, 20)
_UP = re.compile(r"launcher: (\d+) component\(s\) up in ([0-9.]+) s")


def per_process(pids: list[int]) -> tuple[float, float]:
    """(mean RSS, mean PSS) in MiB of `pids`."""
    if not pids:
        return 0.0, 0.0
    return (sum(rss_kib(p) for p in pids) / len(pids) / 1024, sum(pss_kib(p) for p in pids) / len(pids) / 1024)


_PER_PROCESS: dict[str, tuple[float, float]] = {}  # "raw N" / "sugar N" -> (RSS, PSS) per process, MiB


def raw_bringup(supervisor: Any, obs: Observer, names: list[str]) -> tuple[float, float]:
    """Start one `_raw_node.py` per name; (seconds until every one answered, their RSS in MiB). Stops them."""
    from ros_sugar.core.lifecycle_client import LifecycleClient

    clients = [LifecycleClient(obs.node, f"/{name}") for name in names]
    began = time.monotonic()
    procs = [supervisor.start([sys.executable, str(BENCH_DIR / "_raw_node.py"), name], name=name) for name in names]
    ready: list[bool] = []
    deadline = began + 60.0

    def wait(client: Any, proc: Any) -> None:
        ready.append(client.wait_ready(deadline, lambda: proc.poll() is None))

    threads = [threading.Thread(target=wait, args=(c, p)) for c, p in zip(clients, procs, strict=True)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    took = time.monotonic() - began
    rss = tree_rss_mib([p.pid for p in procs])
    _PER_PROCESS[f"raw {len(names)}"] = per_process([p.pid for p in procs])
    for proc in procs:
        proc.send_signal(signal.SIGINT)
    for proc in procs:
        proc.stop(timeout=10.0)
    for client in clients:
        client.destroy()
    if not all(ready) or len(ready) != len(names):
        raise RuntimeError(f"raw bring-up: {ready.count(True)} of {len(names)} nodes answered")
    return took, rss


def sugar_bringup(supervisor: Any, count: int) -> tuple[float, float]:
    """(the Launcher's bring-up time, RSS of the whole tree in MiB) of `_bringup_recipe.py count`; stops it."""
    from ros_sugar.testing import wait_for

    proc = supervisor.start([sys.executable, str(BENCH_DIR / "_bringup_recipe.py"), str(count)],
                            name=f"bringup_{count}")
    try:
        match = wait_for(lambda: _UP.search(proc.output()) or proc.poll() is not None, 60.0 + WAIT,
                         what=f"{count} components up")
        if proc.poll() is not None:
            raise RuntimeError(f"the bring-up of {count} exited with {proc.poll()}: {proc.output()[-2000:]}")
        rss = tree_rss_mib([proc.pid])
        components = [p for p in descendants(proc.pid) if "lib/ros_sugar_monitor/component" in cmdline(p)]
        _PER_PROCESS[f"sugar {count}"] = per_process(components)
    finally:
        proc.send_signal(signal.SIGINT)
        code = proc.wait(30.0)
        proc.stop(timeout=5.0)
    if code != 0:
        raise RuntimeError(f"the bring-up of {count} exited with {code} after SIGINT: {proc.output()[-2000:]}")
    return float(match.group(2)), rss


def run() -> list[Figure]:
    from ros_sugar_monitor.processes import ProcessSupervisor

    figures = []
    with Observer("bench_bringup") as obs, ProcessSupervisor() as supervisor:
        for count in SIZES:
            raw_s, raw_rss = raw_bringup(supervisor, obs, [f"raw_{count}_{i}" for i in range(count)])
            sugar_s, sugar_rss = sugar_bringup(supervisor, count)
            print(f"  {count}: Sugar {sugar_s:.2f} s {sugar_rss:.0f} MiB; raw {raw_s:.2f} s {raw_rss:.0f} MiB")
            limit = {"value_below": 5.0} if count == 20 else {"target": ""}
            figures.append(figure(SECTION, f"{count} component(s): start() -> all ACTIVE vs {count} raw nodes up",
                                  sugar_s, raw_s, "s", **limit))
            figures.append(figure(SECTION, f"{count} component(s): RSS, launcher + Monitor + components vs raw nodes",
                                  sugar_rss, raw_rss, "MiB", target=""))
            (s_rss, s_pss), (r_rss, r_pss) = _PER_PROCESS[f"sugar {count}"], _PER_PROCESS[f"raw {count}"]
            figures.append(figure(SECTION, f"{count} component(s): RSS per component process vs per raw rclpy node",
                                  s_rss, r_rss, "MiB", target=""))
            figures.append(figure(SECTION, f"{count} component(s): PSS per component process vs per raw rclpy node",
                                  s_pss, r_pss, "MiB", target=""))
    return figures
