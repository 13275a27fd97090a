"""(issue 20) A recipe across two hosts, simulated by two network namespaces (src/ros_sugar_monitor/test/two_hosts.py).

- bring-up: the Launcher's own ``N component(s) up in T s`` of the two-host recipe of test_multihost.py
  (component ``arm`` started by the agent of host B) vs the same recipe all on host A;
- partition detection: link down -> the Monitor's ``sugar/partition`` trace line (arm unreachable), vs the
  component's ``heartbeat_timeout`` (the floor: a silence shorter than that is no loss); target <= it + 1 s;
- heal: link up -> the first count of host B heard again by the Monitor, vs the count's own period.
Needs root (network namespaces): skipped, with the reason, otherwise.
"""

from __future__ import annotations

import re
import signal
import sys
import time
from pathlib import Path
from typing import Any

from _common import Figure, figure

SECTION = "issue 20 multihost"
TEST_DIR = Path(__file__).resolve().parent.parent / "src" / "ros_sugar_monitor" / "test"
_UP = re.compile(r"launcher: (\d+) component\(s\) up in ([0-9.]+) s")
COUNT_PERIOD = 0.2  # multihost_components.ARM_CONFIG: loop_rate 5 Hz


def _bring_up(two: Any, one_host: bool) -> tuple[Any, float]:
    from two_hosts import HOST_TIMEOUT, NS_A

    from ros_sugar.testing import wait_for

    argv = [sys.executable, str(TEST_DIR / "multihost_driver.py"), str(HOST_TIMEOUT), *(["--one-host"] if one_host
                                                                                       else [])]
    driver = two.start(NS_A, argv, "driver_one" if one_host else "driver")
    match = wait_for(lambda: _UP.search(driver.output()) or driver.poll() is not None, 90.0, what="the recipe up")
    if driver.poll() is not None:
        raise RuntimeError(f"the driver exited with {driver.poll()}: {driver.output()[-2000:]}")
    return driver, float(match.group(2))


def run() -> list[Figure]:
    sys.path.insert(0, str(TEST_DIR))
    from two_hosts import HEARTBEAT_TIMEOUT, NS_A, TwoHosts, make_link, remove_link, skip_reason

    from ros_sugar.testing import wait_for
    from ros_sugar_monitor.processes import ProcessSupervisor

    reason = skip_reason()
    if reason is not None:
        print(f"  skipped: {reason}")
        return []
    import tempfile

    remove_link()
    try:
        make_link()
        with ProcessSupervisor() as supervisor, tempfile.TemporaryDirectory(prefix="bench-mh-") as tmp:
            two = TwoHosts(supervisor, Path(tmp))
            one, one_s = _bring_up(two, one_host=True)
            one.send_signal(signal.SIGINT)
            one.wait(30.0)
            two.start(NS_A, [sys.executable, str(TEST_DIR / "multihost_observer.py"), str(two.obs_path)], "observer")
            two.start_agent()
            driver, two_s = _bring_up(two, one_host=False)
            wait_for(lambda: any(n.get("heard") for n in two.notes()), 30.0, what="counts of host B heard")
            two.link(False)
            down = time.time()
            marked = wait_for(lambda: [o for o in two.observed() if o.get("event") == "sugar/partition"
                                       and not o["success"] and o["t"] > down], 30.0, poll=0.01, what="unreachable")
            detected = marked[0]["t"] - down
            wait_for(lambda: any(n.get("safe") is True and n["t"] > down for n in two.notes()), 10.0, what="safe")
            two.link(True)
            up = time.time()
            heard = wait_for(lambda: [n for n in two.notes() if n.get("heard") and n["t"] > up], 30.0, poll=0.01,
                             what="events resumed")
            resumed = heard[0]["t"] - up
            driver.send_signal(signal.SIGINT)
            driver.wait(30.0)
    finally:
        remove_link()
    print(f"  bring-up: two hosts {two_s:.2f} s, one host {one_s:.2f} s; partition detected in {detected:.2f} s; "
          f"events resumed {resumed:.2f} s after the heal")
    return [figure(SECTION, "2-host recipe: start() -> all ACTIVE vs the same recipe on 1 host", two_s, one_s, "s",
                   target=""),
            figure(SECTION, "partition: link down -> unreachable vs heartbeat_timeout", detected, HEARTBEAT_TIMEOUT,
                   "s", value_below=HEARTBEAT_TIMEOUT + 1.0),
            figure(SECTION, "heal: link up -> events of host B again vs the count's period", resumed, COUNT_PERIOD, "s",
                   target="")]
