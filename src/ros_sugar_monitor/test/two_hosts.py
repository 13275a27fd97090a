"""Two hosts on one machine: network namespaces joined by a veth pair, for test_multihost.py and bench/multihost.py.

`make_link` makes namespaces A and B and their link (10.213.116.0/30, a multicast route on each end),
`remove_link` deletes them; `TwoHosts` starts processes on either host (Fast DDS on UDP only: its
shared-memory transport would cross the namespaces) and reads what they wrote; `running` finds a component's
processes and the namespace of each, on both hosts.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

import jsonl_notes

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


def skip_reason() -> str | None:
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


def make_link() -> None:
    steps = [("netns", "add", NS_A), ("netns", "add", NS_B),
             ("link", "add", VETH_A, "type", "veth", "peer", "name", VETH_B),
             ("link", "set", VETH_A, "netns", NS_A), ("link", "set", VETH_B, "netns", NS_B)]
    for ns, veth, addr in ((NS_A, VETH_A, ADDR_A), (NS_B, VETH_B, ADDR_B)):
        steps += [("-n", ns, "link", "set", "lo", "up"), ("-n", ns, "addr", "add", addr, "dev", veth),
                  ("-n", ns, "link", "set", veth, "up"), ("-n", ns, "route", "add", "224.0.0.0/4", "dev", veth)]
    for step in steps:
        done = _ip(*step)
        assert done.returncode == 0, f"ip {' '.join(step)}: {done.stderr}"


def remove_link() -> None:
    for ns in (NS_A, NS_B):
        _ip("netns", "del", ns)  # its end of the veth pair goes with it


def netns(pid: int) -> str | None:
    try:
        return os.readlink(f"/proc/{pid}/ns/net")
    except OSError:
        return None


def running(node: str) -> list[tuple[int, str | None]]:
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
            found.append((pid, netns(pid)))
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
