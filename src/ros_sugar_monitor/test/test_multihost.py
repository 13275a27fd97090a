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
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import jsonl_notes
import pytest

from ros_sugar.testing.waiting import wait_for
from ros_sugar_monitor.processes import ManagedProcess, ProcessSupervisor, proc_table, resolve_executable

HERE = Path(__file__).resolve().parent
HEARTBEAT_TIMEOUT = 1.0  # multihost_components.ARM_CONFIG
HOST_TIMEOUT = 3.0
_TAG = f"{os.getpid() % 100000}"
NS_A, NS_B = f"sugA{_TAG}", f"sugB{_TAG}"
VETH_A, VETH_B = f"vsa{_TAG}", f"vsb{_TAG}"
ADDR_A, ADDR_B = "10.213.116.1/30", "10.213.116.2/30"


def _ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10.0)


def _skip_reason() -> str | None:
    if os.geteuid() != 0:
        return "two simulated hosts need network namespaces: run as root (CI does)"
    if shutil.which("ip") is None:
        return "two simulated hosts need `ip netns` (iproute2): not installed"
    probe = f"sugP{_TAG}"
    made = _ip("netns", "add", probe)
    if made.returncode != 0:
        return f"`ip netns add` is not possible here: {made.stderr.strip()[:200]}"
    _ip("netns", "del", probe)
    return None


def _make_link() -> None:
    steps = [("netns", "add", NS_A), ("netns", "add", NS_B),
             ("link", "add", VETH_A, "type", "veth", "peer", "name", VETH_B),
             ("link", "set", VETH_A, "netns", NS_A), ("link", "set", VETH_B, "netns", NS_B)]
    for ns, veth, addr in ((NS_A, VETH_A, ADDR_A), (NS_B, VETH_B, ADDR_B)):
        steps += [("-n", ns, "link", "set", "lo", "up"), ("-n", ns, "addr", "add", addr, "dev", veth),
                  ("-n", ns, "link", "set", veth, "up"), ("-n", ns, "route", "add", "224.0.0.0/4", "dev", veth)]
    for step in steps:
        done = _ip(*step)
        assert done.returncode == 0, f"ip {' '.join(step)}: {done.stderr}"


def _remove_link() -> None:
    for ns in (NS_A, NS_B):
        _ip("netns", "del", ns)  # its end of the veth pair goes with it


def _netns(pid: int) -> str | None:
    try:
        return os.readlink(f"/proc/{pid}/ns/net")
    except OSError:
        return None


def _running(node: str) -> list[tuple[int, str | None]]:
    """(pid, network namespace) of every live process of component `node` (by its ``__node:=`` remap)."""
    found = []
    for pid, _ppid, _pgrp, state in proc_table():
        if state in ("Z", "X"):
            continue
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"__node:={node}".encode() in argv:
            found.append((pid, _netns(pid)))
    return found


class TwoHosts:
    def __init__(self, supervisor: ProcessSupervisor, tmp: Path) -> None:
        self.supervisor, self.tmp = supervisor, tmp
        self.notes_path, self.obs_path = tmp / "notes.jsonl", tmp / "observed.jsonl"
        self.env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_LOCALHOST_ONLY": "0",
                    "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4", "SUGAR_MH_NOTES": str(self.notes_path),
                    "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
        self.agent: ManagedProcess | None = None
        self.driver: ManagedProcess | None = None
        self.netns_a: str | None = None
        self.netns_b: str | None = None

    def start(self, ns: str, argv: list[str], name: str) -> ManagedProcess:
        return self.supervisor.start(["ip", "netns", "exec", ns, *argv], name=name, env=self.env,
                                     log_path=self.tmp / f"{name}.log")

    def start_agent(self) -> ManagedProcess:
        self.agent = self.start(NS_B, [str(resolve_executable("ros_sugar_monitor", "sugar")), "host", "--name",
                                       "arm_pc"], "agent")
        return self.agent

    def notes(self) -> list[dict[str, Any]]:
        return jsonl_notes.read(str(self.notes_path))

    def observed(self) -> list[dict[str, Any]]:
        return jsonl_notes.read(str(self.obs_path))

    def driver_says(self, text: str) -> bool:
        return self.driver is not None and text in self.driver.output()

    def link(self, up: bool) -> None:
        done = _ip("-n", NS_B, "link", "set", VETH_B, "up" if up else "down")
        assert done.returncode == 0, done.stderr
        if up:
            _ip("-n", NS_B, "route", "replace", "224.0.0.0/4", "dev", VETH_B)


@pytest.fixture(scope="module")
def hosts(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TwoHosts]:
    reason = _skip_reason()
    if reason is not None:
        pytest.skip(reason)
    tmp = tmp_path_factory.mktemp("multihost")
    _remove_link()
    try:
        _make_link()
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
        _remove_link()


def test_a_two_host_recipe_comes_up_and_events_cross(hosts: TwoHosts) -> None:
    assert hosts.driver is not None and hosts.agent is not None
    wait_for(lambda: hosts.driver_says("launcher: up") or hosts.driver.poll() is not None, 40.0,  # type: ignore[union-attr]
             poll=0.05, what="the two-host recipe up")
    assert hosts.driver_says("launcher: up"), hosts.driver.output()[-3000:]
    hosts.netns_a, hosts.netns_b = _netns(hosts.driver.pid), _netns(hosts.agent.pid)
    assert hosts.netns_a and hosts.netns_b and hosts.netns_a != hosts.netns_b
    arm = _running("arm")
    assert [ns for _, ns in arm] == [hosts.netns_b], arm  # one arm, on host B
    assert [ns for _, ns in _running("ticker")] == [hosts.netns_a]
    # an event on host A over a topic of host B; a method of the component on B run by an event on A
    wait_for(lambda: any(n.get("heard") and n["netns"] == hosts.netns_a for n in hosts.notes()), 15.0, poll=0.05,
             what="a count of host B heard by the Monitor on host A")
    wait_for(lambda: any("wave" in n and n["netns"] == hosts.netns_b for n in hosts.notes()), 15.0, poll=0.05,
             what="arm.wave run on host B by an event on host A")


def test_a_remote_component_killed_is_respawned_by_its_agent(hosts: TwoHosts) -> None:
    [(pid, _)] = _running("arm")
    started = time.time()
    os.kill(pid, signal.SIGKILL)
    wait_for(lambda: [p for p, _ in _running("arm") if p != pid], 15.0, poll=0.05, what="a new arm process")
    [(new, ns)] = _running("arm")
    assert ns == hosts.netns_b
    wait_for(lambda: any(n.get("activated") and n["pid"] == new and n["t"] > started for n in hosts.notes()), 20.0,
             poll=0.05, what="the respawned arm ACTIVE again (brought up by its agent)")
    wait_for(lambda: any(n.get("pid") == new and "wave" in n for n in hosts.notes()), 20.0, poll=0.05,
             what="the respawned arm driven from host A again")
    assert hosts.agent is not None and hosts.agent.poll() is None


def test_hostile_requests_are_refused_and_the_agent_lives_on(hosts: TwoHosts) -> None:
    [(arm, _)] = _running("arm")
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
    assert _running("arm") == [(arm, hosts.netns_b)] and not _running("intruder")
    assert not Path("/tmp/owned").exists()


def test_a_partition_is_unreachable_not_dead_and_heals(hosts: TwoHosts) -> None:
    [(arm, _)] = _running("arm")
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
        assert _running("arm") == [(arm, hosts.netns_b)]  # no second instance, anywhere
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
    assert _running("arm") == [(arm, hosts.netns_b)]


def test_the_agent_killed_takes_its_components_and_the_host_is_lost(hosts: TwoHosts) -> None:
    assert hosts.agent is not None
    wait_for(lambda: hosts.driver_says("host 'arm_pc' back"), 10.0, poll=0.05, what="host back after the heal")
    said = hosts.driver.output().count("host 'arm_pc' lost") if hosts.driver else 0
    os.kill(hosts.agent.pid, signal.SIGKILL)
    wait_for(lambda: not _running("arm"), 10.0, poll=0.05, what="the agent's component gone with it")
    wait_for(lambda: hosts.driver is not None and hosts.driver.output().count("host 'arm_pc' lost") > said,
             HOST_TIMEOUT + 5.0, poll=0.05, what="the Launcher reporting the host lost")


def test_stop_leaves_no_process_on_either_host(hosts: TwoHosts) -> None:
    assert hosts.driver is not None
    hosts.driver.send_signal(signal.SIGINT)
    assert hosts.driver.wait(30.0) == 0, hosts.driver.output()[-3000:]
    for node in ("arm", "ticker"):
        assert not _running(node), node
    monitors = [pid for pid, ppid, _, state in proc_table() if ppid == hosts.driver.pid and state not in ("Z", "X")]
    assert not monitors
