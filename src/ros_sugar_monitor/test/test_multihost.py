"""A recipe across two hosts, simulated by two network namespaces joined by a veth pair (issue 20).

Host A runs the Launcher (`multihost_driver.py`: the Monitor and component ``ticker``) and an observer of
/diagnostics, /sugar/events and /sugar/recoveries; host B (``arm_pc``) runs the host agent, which runs
component ``arm``. The two namespaces, their link (10.213.116.0/30, a multicast route on each end) and every
process are made by one module fixture and removed when the module ends, whatever happened. Fast DDS's
shared-memory transport is off (UDP only), so that the link really is the only way between the hosts.

The tests share that fixture and run in order (each leaves the system as the next expects): up, events and a
remote method; kill -9 of the remote component; hostile requests to the agent; a partition; kill -9 of the
agent; stop. Skipped, with the reason, where network namespaces cannot be made (not root, no ``ip netns``).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from two_hosts import (
    HEARTBEAT_TIMEOUT,
    HERE,
    HOST_TIMEOUT,
    NS_A,
    NS_B,
    TwoHosts,
    make_link,
    netns,
    remove_link,
    running,
    skip_reason,
)

from ros_sugar.testing.waiting import wait_for
from ros_sugar_monitor.processes import ProcessSupervisor, proc_table


@pytest.fixture(scope="module")
def hosts(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TwoHosts]:
    reason = skip_reason()
    if reason is not None:
        pytest.skip(reason)
    tmp = tmp_path_factory.mktemp("multihost")
    remove_link()
    try:
        make_link()
        with ProcessSupervisor() as supervisor:
            two = TwoHosts(supervisor, tmp)
            two.start(NS_A, [sys.executable, str(HERE / "multihost_observer.py"), str(two.obs_path)], "observer")
            two.start_agent()
            two.driver = two.start(NS_A, [sys.executable, str(HERE / "multihost_driver.py"), str(HOST_TIMEOUT)],
                                   "driver")
            try:
                yield two
            finally:
                if two.driver.poll() is None:
                    two.driver.stop(signal.SIGINT, 20.0)
    finally:
        remove_link()


def test_a_two_host_recipe_comes_up_and_events_cross(hosts: TwoHosts) -> None:
    assert hosts.driver is not None and hosts.agent is not None
    wait_for(lambda: hosts.driver_says("launcher: up") or hosts.driver.poll() is not None, 40.0,  # type: ignore[union-attr]
             poll=0.05, what="the two-host recipe up")
    assert hosts.driver_says("launcher: up"), hosts.driver.output()[-3000:]
    hosts.netns_a, hosts.netns_b = netns(hosts.driver.pid), netns(hosts.agent.pid)
    assert hosts.netns_a and hosts.netns_b and hosts.netns_a != hosts.netns_b
    arm = running("arm")
    assert [ns for _, ns in arm] == [hosts.netns_b], arm  # one arm, on host B
    assert [ns for _, ns in running("ticker")] == [hosts.netns_a]
    # an event on host A over a topic of host B; a method of the component on B run by an event on A
    wait_for(lambda: any(n.get("heard") and n["netns"] == hosts.netns_a for n in hosts.notes()), 15.0, poll=0.05,
             what="a count of host B heard by the Monitor on host A")
    wait_for(lambda: any("wave" in n and n["netns"] == hosts.netns_b for n in hosts.notes()), 15.0, poll=0.05,
             what="arm.wave run on host B by an event on host A")


def test_a_remote_component_killed_is_respawned_by_its_agent(hosts: TwoHosts) -> None:
    [(pid, _)] = running("arm")
    started = time.time()
    os.kill(pid, signal.SIGKILL)
    wait_for(lambda: [p for p, _ in running("arm") if p != pid], 15.0, poll=0.05, what="a new arm process")
    [(new, ns)] = running("arm")
    assert ns == hosts.netns_b
    wait_for(lambda: any(n.get("activated") and n["pid"] == new and n["t"] > started for n in hosts.notes()), 20.0,
             poll=0.05, what="the respawned arm ACTIVE again (brought up by its agent)")
    wait_for(lambda: any(n.get("pid") == new and "wave" in n for n in hosts.notes()), 20.0, poll=0.05,
             what="the respawned arm driven from host A again")
    assert hosts.agent is not None and hosts.agent.poll() is None


def test_hostile_requests_are_refused_and_the_agent_lives_on(hosts: TwoHosts) -> None:
    [(arm, _)] = running("arm")
    proc = hosts.start(NS_B, [sys.executable, str(HERE / "multihost_hostile.py"), "arm_pc"], "hostile")
    assert proc.wait(60.0) == 0, proc.output()[-3000:]
    line = next(x for x in proc.output().splitlines() if x.startswith("HOSTILE "))
    results = json.loads(line[len("HOSTILE "):])
    for case in ("outside the index", "a path", "a relative path", "a command line", "huge params",
                 "malformed params", "a param that is no parameter", "a param that is not JSON", "a bad class",
                 "a bad name", "an unknown op", "a second instance"):
        ok, reason = results[case]
        assert not ok and reason, (case, results[case])
    assert "no second instance" in results["a second instance"][1]
    assert "never run" in results["a path"][1] and "not run" in results["outside the index"][1]
    flood = results["flood"]
    assert flood["refused"] > 0 and flood["answered"] > flood["refused"], flood
    ok, status = results["after"]
    assert ok and [c["name"] for c in status["components"].values()] == ["arm"]
    assert running("arm") == [(arm, hosts.netns_b)] and not running("intruder")
    assert not Path("/tmp/owned").exists()


def test_a_partition_is_unreachable_not_dead_and_heals(hosts: TwoHosts) -> None:
    [(arm, _)] = running("arm")
    hosts.link(False)
    down = time.time()
    try:
        marked = wait_for(lambda: [o for o in hosts.observed() if o.get("event") == "sugar/partition"
                                   and o["action"] == "arm" and not o["success"] and o["t"] > down],
                          HEARTBEAT_TIMEOUT + 5.0, poll=0.02, what="arm marked unreachable")
        detected = marked[0]["t"] - down
        assert detected <= HEARTBEAT_TIMEOUT + 1.0, detected
        wait_for(lambda: any(o.get("diag", "").endswith("/arm") and o["message"].startswith("UNREACHABLE")
                             and o["t"] > down for o in hosts.observed()), 5.0, poll=0.05,
                 what="UNREACHABLE in /diagnostics")
        wait_for(lambda: any(n.get("safe") is True and n["t"] > down for n in hosts.notes()), 5.0, poll=0.05,
                 what="arm in its safe state (the Monitor unheard on host B)")
        wait_for(lambda: any(o.get("event") == "tick" and o["outcome"].startswith("unreachable")
                             and o["t"] > down for o in hosts.observed()), 5.0, poll=0.05,
                 what="arm.wave refused at once: unreachable")
        wait_for(lambda: hosts.driver_says("host 'arm_pc' lost"), HOST_TIMEOUT + 3.0, poll=0.05,
                 what="the Launcher reporting the host lost")
        assert running("arm") == [(arm, hosts.netns_b)]  # no second instance, anywhere
    finally:
        hosts.link(True)
    up = time.time()
    wait_for(lambda: any(o.get("recovery") == "arm" and o["source"] == "partition" and o["closed"]
                         and o["t"] > up for o in hosts.observed()), 20.0, poll=0.05, what="the episode closed")
    record = [o for o in hosts.observed() if o.get("recovery") == "arm" and o["source"] == "partition"
              and o["closed"]][-1]
    assert "reachable again after" in record["detail"] and "refused" in record["detail"], record
    wait_for(lambda: any(n.get("heard") and n["t"] > up for n in hosts.notes()), 10.0, poll=0.05,
             what="events resumed after the heal")
    wait_for(lambda: any(n.get("safe") is False and n["t"] > up for n in hosts.notes()), 10.0, poll=0.05,
             what="arm out of its safe state")
    assert running("arm") == [(arm, hosts.netns_b)]


def test_stop_leaves_no_process_on_either_host(hosts: TwoHosts) -> None:
    assert hosts.driver is not None and hosts.agent is not None
    wait_for(lambda: hosts.driver_says("host 'arm_pc' back"), 10.0, poll=0.05, what="host back after the heal")
    children = [pid for pid, ppid, _, state in proc_table() if ppid == hosts.driver.pid and state not in ("Z", "X")]
    assert len(children) == 2, children  # the Monitor and ticker; arm is the agent's
    hosts.driver.send_signal(signal.SIGINT)
    assert hosts.driver.wait(30.0) == 0, hosts.driver.output()[-3000:]
    assert hosts.driver_says("host 'arm_pc': the recipe's components stopped")
    for node in ("arm", "ticker"):
        assert not running(node), node
    alive = {pid for pid, _, _, state in proc_table() if state not in ("Z", "X")}
    assert not alive & set(children), children
    assert hosts.agent.poll() is None  # the agent stays, for the next recipe


def test_the_agent_killed_takes_its_components_and_the_host_is_lost(hosts: TwoHosts) -> None:
    assert hosts.agent is not None
    hosts.driver = hosts.start(NS_A, [sys.executable, str(HERE / "multihost_driver.py"), str(HOST_TIMEOUT)],
                               "driver2")
    wait_for(lambda: hosts.driver_says("launcher: up") or hosts.driver.poll() is not None, 40.0,  # type: ignore[union-attr]
             poll=0.05, what="the recipe up again")
    assert hosts.driver_says("launcher: up"), hosts.driver.output()[-3000:]
    assert [ns for _, ns in running("arm")] == [hosts.netns_b]
    os.kill(hosts.agent.pid, signal.SIGKILL)
    wait_for(lambda: not running("arm"), 10.0, poll=0.05, what="the agent's component gone with it")
    wait_for(lambda: hosts.driver_says("host 'arm_pc' lost"), HOST_TIMEOUT + 5.0, poll=0.05,
             what="the Launcher reporting the host lost")
    hosts.driver.send_signal(signal.SIGINT)
    assert hosts.driver.wait(30.0) == 0, hosts.driver.output()[-3000:]
    for node in ("arm", "ticker"):
        assert not running(node), node
